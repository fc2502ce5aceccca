"""The ``mineflood`` command line: a click group whose sub-commands live in their own modules.

Sub-commands are imported only when they run, so ``mineflood info`` does not pay for
compiling the solver. To add one (``forecast``, ``plot``, ``escape``, ...):

1. write ``coupling/<name>_cmd.py`` defining a ``click.Command`` (``@click.command("<name>")``);
2. add ``"<name>": "coupling.<name>_cmd:<function>"`` to :data:`SUBCOMMANDS` below.

A sub-command raises :class:`mines.MineError` for bad input (exit status 2) and lets
any other exception escape for a failed run (exit status 1); see :mod:`coupling.cli_errors`.
"""
from __future__ import annotations

import importlib

import click

from .cli_errors import reported_errors

# name -> "module:attribute" of the click command. Keep sorted; one line per sub-command.
SUBCOMMANDS: dict[str, str] = {
    "detail": "coupling.detail_cmd:detail",
    "forecast": "coupling.forecast_cmd:forecast",
    "info": "coupling.info_cmd:info",
    "plot": "coupling.plot_cmd:plot",
    "escape": "coupling.escape_cmd:escape",
    "ensemble": "coupling.ensemble_cmd:ensemble",
}


class LazyGroup(click.Group):
    """A click group that imports each sub-command's module on first use and reports its errors."""

    def __init__(self, *args, lazy: dict[str, str] | None = None, **kwargs):
        super().__init__(*args, **kwargs)
        self.lazy = dict(lazy or {})

    def list_commands(self, ctx: click.Context) -> list[str]:
        return sorted({*super().list_commands(ctx), *self.lazy})

    def get_command(self, ctx: click.Context, name: str) -> click.Command | None:
        if name in self.lazy:
            module, _, attr = self.lazy[name].partition(":")
            cmd = getattr(importlib.import_module(module), attr)
            if not isinstance(cmd, click.Command):
                raise TypeError(f"{self.lazy[name]} is not a click command")
            return cmd
        return super().get_command(ctx, name)

    def invoke(self, ctx: click.Context):
        with reported_errors(debug=bool(ctx.params.get("debug"))):
            return super().invoke(ctx)


@click.group(name="mineflood", cls=LazyGroup, lazy=SUBCOMMANDS,
             context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="mineflood", prog_name="mineflood")
@click.option("--debug", is_flag=True, help="Show the full traceback when a command fails.")
def main(debug: bool) -> None:
    """mineflood: flood forecasts for underground mines.

    A MINE is a mine file (.toml), a SWMM model (.inp), a built-in mine (see
    'mineflood info --list') or a generated mine 'synthetic:N[:SEED]'.

    Exit status: 0 success, 1 the run failed, 2 bad input (mine, scenario or option).
    """


if __name__ == "__main__":
    main(prog_name="mineflood")
