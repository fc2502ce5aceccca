"""Cross-section geometry of mine roadways as functions of the water depth.

Every function takes the shape code and the three shape parameters so that it can
be called from inside Numba kernels over flat arrays:

* ``width``  -- floor width (m); the diameter for a circle,
* ``height`` -- clear height from floor to roof crown (m),
* ``top``    -- roof width (m) for a trapezoid (unused otherwise).

Depth ``y`` is measured vertically from the floor (invert), in metres. All
formulas are exact for the shape; above the roof (``y > height``) the open-channel
quantities are clamped at their full values: a full roadway's pressurisation is the
network solver's business, not the geometry's.

Shapes:

* RECTANGLE -- closed rectangle.
* ARCH      -- rectangle of wall height ``height - width/2`` with a semicircular roof
               of radius ``width/2`` (the common arched roadway profile).
* TRAPEZOID -- floor width ``width``, roof width ``top`` (``top < width`` is the
               usual timbered roadway that narrows upwards).
* CIRCLE    -- circle of diameter ``width`` (``height`` must equal ``width``).
"""
from __future__ import annotations

import math

import numba as nb

RECTANGLE = 0
ARCH = 1
TRAPEZOID = 2
CIRCLE = 3

SHAPE_CODES = {"rectangle": RECTANGLE, "arch": ARCH, "trapezoid": TRAPEZOID, "circle": CIRCLE}
SHAPE_NAMES = {v: k for k, v in SHAPE_CODES.items()}

_jit = nb.njit(cache=True)


@_jit
def _clamp_depth(height, y):
    if y <= 0.0:
        return 0.0
    if y >= height:
        return height
    return y


@_jit
def wetted_area(shape, width, height, top, y):
    """Flow area (m^2) below depth ``y`` (m)."""
    y = _clamp_depth(height, y)
    if shape == RECTANGLE:
        return width * y
    if shape == ARCH:
        r = 0.5 * width
        hw = height - r
        if y <= hw:
            return width * y
        s = y - hw
        if s <= 0.5 * r:
            q = max(r * r - s * s, 0.0)
            return width * hw + s * math.sqrt(q) + r * r * math.asin(min(s / r, 1.0))
        # near the crown: the half disc less the small segment above the water
        return width * hw + 0.5 * math.pi * r * r - circle_segment_area(r, r - s)
    if shape == TRAPEZOID:
        m = 0.5 * (top - width) / height
        return (width + m * y) * y
    # circle
    r = 0.5 * width
    if y <= r:
        return circle_segment_area(r, y)
    return math.pi * r * r - circle_segment_area(r, 2.0 * r - y)


@_jit
def _theta_minus_sin(theta):
    """theta - sin(theta), by its series where the difference would cancel."""
    if theta < 1e-2:
        t2 = theta * theta
        return theta * t2 / 6.0 * (1.0 - t2 / 20.0 * (1.0 - t2 / 42.0))
    return theta - math.sin(theta)


@_jit
def circle_segment_area(r, d):
    """Area (m^2) of the segment of depth d (0 <= d <= r) cut from a circle of radius r:
    r^2 (theta - sin theta) / 2 with theta = 4 asin(sqrt(d / 2r)), accurate as d -> 0."""
    if d <= 0.0:
        return 0.0
    theta = 4.0 * math.asin(math.sqrt(min(d / (2.0 * r), 0.5)))
    return 0.5 * r * r * _theta_minus_sin(theta)


@_jit
def _segment_depth(r, a):
    """Depth d of the circle segment of area a (0 <= a <= pi r^2 / 2), by Newton on theta."""
    if a <= 0.0:
        return 0.0
    target = 2.0 * a / (r * r)            # = theta - sin(theta), theta in [0, pi]
    theta = min((6.0 * target) ** (1.0 / 3.0), math.pi)
    for _ in range(60):
        f = _theta_minus_sin(theta) - target
        dfd = 1.0 - math.cos(theta)
        if dfd <= 0.0:
            break
        step = f / dfd
        theta_new = min(max(theta - step, 0.5 * theta), math.pi)
        if abs(theta_new - theta) <= 1e-16 * theta:
            theta = theta_new
            break
        theta = theta_new
    s4 = math.sin(0.25 * theta)
    return 2.0 * r * s4 * s4


@_jit
def top_width(shape, width, height, top, y):
    """Width of the free surface (m) at depth ``y``; zero at and above a curved crown."""
    if y < 0.0:
        return 0.0
    if y >= height:
        if shape == RECTANGLE:
            return width
        if shape == TRAPEZOID:
            return top
        return 0.0
    if shape == RECTANGLE:
        return width
    if shape == ARCH:
        r = 0.5 * width
        hw = height - r
        if y <= hw:
            return width
        s = y - hw
        return 2.0 * math.sqrt(max(r * r - s * s, 0.0))
    if shape == TRAPEZOID:
        m = 0.5 * (top - width) / height
        return width + 2.0 * m * y
    r = 0.5 * width
    t = y - r
    return 2.0 * math.sqrt(max(r * r - t * t, 0.0))


@_jit
def full_area(shape, width, height, top):
    """Area of the full cross-section (m^2)."""
    return wetted_area(shape, width, height, top, height)


@_jit
def wetted_perimeter(shape, width, height, top, y):
    """Wetted perimeter (m) at depth ``y``; a full section includes its roof."""
    if y <= 0.0:
        return 0.0
    full = y >= height
    y = _clamp_depth(height, y)
    if shape == RECTANGLE:
        p = width + 2.0 * y
        if full:
            p += width
        return p
    if shape == ARCH:
        r = 0.5 * width
        hw = height - r
        if y <= hw:
            return width + 2.0 * y
        s = y - hw
        return width + 2.0 * hw + 2.0 * r * math.asin(min(s / r, 1.0))
    if shape == TRAPEZOID:
        m = 0.5 * (top - width) / height
        p = width + 2.0 * y * math.sqrt(1.0 + m * m)
        if full:
            p += top
        return p
    r = 0.5 * width
    theta = 2.0 * math.acos(max(-1.0, min(1.0, 1.0 - y / r)))
    return r * theta


@_jit
def hydraulic_radius(shape, width, height, top, y):
    """Hydraulic radius A/P (m); zero for a dry section."""
    p = wetted_perimeter(shape, width, height, top, y)
    if p <= 0.0:
        return 0.0
    return wetted_area(shape, width, height, top, y) / p


@_jit
def area_integral(shape, width, height, top, y):
    """F(y) = integral of the flow area from 0 to y (m^3 per m of length).

    Above the roof the area stays at its full value, so F grows linearly there. This
    gives the exact volume of a sloping cell: V(eta) = dx/dz [F(eta-z_low) - F(eta-z_high)].
    """
    if y <= 0.0:
        return 0.0
    yy = min(y, height)
    if shape == RECTANGLE:
        f = 0.5 * width * yy * yy
    elif shape == TRAPEZOID:
        m = 0.5 * (top - width) / height
        f = 0.5 * width * yy * yy + m * yy * yy * yy / 3.0
    elif shape == ARCH:
        r = 0.5 * width
        hw = height - r
        if yy <= hw:
            f = 0.5 * width * yy * yy
        else:
            s = yy - hw
            q = math.sqrt(max(r * r - s * s, 0.0))
            f = (0.5 * width * hw * hw + width * hw * s
                 + (r * r * r - q * q * q) / 3.0
                 + r * r * (s * math.asin(min(s / r, 1.0)) + q - r))
    else:
        r = 0.5 * width
        t = yy - r
        q = math.sqrt(max(r * r - t * t, 0.0))
        f = (r * r * 0.5 * math.pi * t + r * r * (t * math.asin(max(-1.0, min(t / r, 1.0))) + q)
             - q * q * q / 3.0)
    if y > height:
        f += full_area(shape, width, height, top) * (y - height)
    return f


@_jit
def depth_from_area(shape, width, height, top, area):
    """Depth (m) whose flow area is ``area`` (m^2); clamped to [0, height].

    Closed forms for the rectangle and trapezoid; safeguarded Newton (bisection
    fallback) on the curved parts, converged to ~1e-14 relative.
    """
    if area <= 0.0:
        return 0.0
    afull = full_area(shape, width, height, top)
    if area >= afull:
        return height
    if shape == RECTANGLE:
        return area / width
    if shape == TRAPEZOID:
        m = 0.5 * (top - width) / height
        disc = width * width + 4.0 * m * area
        return 2.0 * area / (width + math.sqrt(max(disc, 0.0)))
    if shape == CIRCLE:
        r = 0.5 * width
        half = 0.5 * math.pi * r * r
        if area <= half:
            return _segment_depth(r, area)
        return 2.0 * r - _segment_depth(r, afull - area)
    lo = 0.0
    hi = height
    if shape == ARCH:
        r = 0.5 * width
        hw = height - r
        if area <= width * hw:
            return area / width
        deficit = afull - area
        if deficit <= circle_segment_area(r, 0.5 * r):
            # near the crown: invert the small segment above the water
            return height - _segment_depth(r, deficit)
        lo = hw
    y = lo + (hi - lo) * 0.5
    for _ in range(100):
        f = wetted_area(shape, width, height, top, y) - area
        if f > 0.0:
            hi = y
        else:
            lo = y
        t = top_width(shape, width, height, top, y)
        if t > 0.0:
            ynew = y - f / t
        else:
            ynew = 0.5 * (lo + hi)
        if ynew <= lo or ynew >= hi:
            ynew = 0.5 * (lo + hi)
        if abs(ynew - y) <= 1e-15 * height:
            y = ynew
            break
        y = ynew
    return y


# sizes a cross-section can have (m): a 1 cm drain hole to a 1 km cavern; outside that a
# value is a unit slip, and 1e-300 would divide by zero
SECTION_MIN_M = 0.01
SECTION_MAX_M = 1000.0


def validate_shape(shape: str, width: float, height: float, top: float | None) -> str | None:
    """Return a message describing what is wrong with a cross-section, or None."""
    if shape not in SHAPE_CODES:
        return f"unknown cross-section shape {shape!r}; use one of {', '.join(SHAPE_CODES)}"
    for name, v in (("width", width), ("height", height)):
        if v is None or not math.isfinite(v) or v <= 0.0:
            return f"{name} must be a positive finite number of metres, got {v!r}"
        if not SECTION_MIN_M <= v <= SECTION_MAX_M:
            return (f"{name} = {v:g} m is outside {SECTION_MIN_M:g}-{SECTION_MAX_M:g} m; give the cross-section's "
                    f"size in metres")
    if shape == ARCH or shape == "arch":
        if height < 0.5 * width:
            return (f"an arch needs height >= width/2 (a semicircular roof of radius width/2 on "
                    f"walls of height height - width/2), got width={width}, height={height}")
    if shape == "trapezoid":
        if top is None or not math.isfinite(top) or top <= 0.0:
            return f"a trapezoid needs a positive roof width 'top_width', got {top!r}"
        if not SECTION_MIN_M <= top <= SECTION_MAX_M:
            return f"top_width = {top:g} m is outside {SECTION_MIN_M:g}-{SECTION_MAX_M:g} m"
    if shape == "circle" and abs(height - width) > 1e-9 * width:
        return f"a circle has height equal to its diameter (width={width}), got height={height}"
    return None
