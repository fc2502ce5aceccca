"""``mineflood escape``: route to safety and latest departure over a forecast (registered by coupling.cli)."""
from __future__ import annotations

import json
import math
import re
import click

_UNITS = {"s": 1.0, "sec": 1.0, "m": 60.0, "min": 60.0, "h": 3600.0, "hr": 3600.0, "d": 86400.0}


def parse_time(text: str) -> float:
    """Seconds from "5400", "90min", "1.5h", "1h30m", "2h 15m 10s" (ValueError otherwise)."""
    s = text.strip().lower().replace(" ", "")
    try:
        v = float(s)
    except ValueError:
        pass
    else:
        if not (math.isfinite(v) and v >= 0.0):
            raise ValueError(f"{text!r} is not a time after the inrush start (a finite number of seconds >= 0, "
                             f"or such as 90min, 1.5h or 1h30m)")
        return v
    parts = re.findall(r"(\d+(?:\.\d*)?|\.\d+)([a-z]+)", s)
    if not parts or "".join(a + b for a, b in parts) != s or any(u not in _UNITS for _, u in parts):
        raise ValueError(f"{text!r} is not a time such as 5400, 90min, 1.5h or 1h30m")
    return sum(float(a) * _UNITS[u] for a, u in parts)


class _Time(click.ParamType):
    name = "TIME"

    def convert(self, value, param, ctx):
        if isinstance(value, (int, float)):
            return float(value)
        try:
            return parse_time(value)
        except ValueError as e:
            self.fail(str(e), param, ctx)


@click.command("escape")
@click.argument("forecast", type=click.Path(dir_okay=False))
@click.option("--from", "from_node", required=True, metavar="NODE", help="Where the people are.")
@click.option("--to", "to_nodes", default=None, metavar="NODE,...",
              help="Safe places to reach (default: every outlet, shaft top and refuge).")
@click.option("--walk-speed", type=float, default=1.0, show_default=True,
              help="Walking speed in m/s (in water and the dark, 0.5-1 m/s is realistic).")
@click.option("--now", type=_Time(), default=None,
              help="Time after the inrush at which the question is asked (e.g. 45min, 1h30m; "
                   "default: the start of the forecast).")
@click.option("--impassable-depth", type=float, default=None,
              help="Depth (m) at which a place is impassable (default: the forecast file's, 0.5 m).")
@click.option("--hazard", "depth_velocity", type=float, default=None,
              help="Depth x velocity (m2/s) at which a roadway is impassable (default: the file's, 0.6).")
@click.option("--json", "as_json", is_flag=True, help="Print the answer as JSON.")
def escape(forecast, from_node, to_nodes, walk_speed, now, impassable_depth, depth_velocity, as_json):
    """Safest route from --from to a safe place over the forecast FORECAST (.nc), and the latest
    departure time that still gets through (with the hazard that closes the route after it)."""
    from .cli_errors import BadInput
    from .escape import Forecast, format_text, latest_departure
    from .writers.ncread import ForecastFileError

    targets = [s.strip() for s in to_nodes.split(",") if s.strip()] if to_nodes else None
    try:
        fc = Forecast.from_netcdf(forecast)
        result = latest_departure(fc, from_node, targets, walk_speed, now=now, impassable_depth=impassable_depth,
                                  impassable_depth_velocity=depth_velocity)
    except KeyError as e:                      # an unknown node: exit status 2
        raise BadInput(str(e.args[0])) from e
    except (ForecastFileError, ValueError, OSError) as e:
        raise BadInput(str(e) if str(forecast) in str(e) else f"{forecast}: {e}") from e
    if as_json:
        click.echo(json.dumps(result.to_dict(), indent=2))
    else:
        click.echo(format_text(result))
