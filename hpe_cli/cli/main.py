"""The `hpe` command group: one module per subcommand, loaded when it runs."""

from __future__ import annotations

import importlib
import logging
import os
import sys

import click

from hpe_cli import __version__
from hpe_cli.core import signals
from hpe_cli.core.errors import HpeError
from hpe_cli.core.signals import Interrupted

# name -> (module, one-line help); the module is imported only when the command runs,
# so `hpe --help` and `hpe info` never pay for open3d or the synthetic renderer.
COMMANDS: dict[str, tuple[str, str]] = {
    "calibrate": ("hpe_cli.cli.calibrate", "Measure a user's hand into a calibration profile."),
    "evaluate": (
        "hpe_cli.cli.evaluate",
        "Compare poses with ground truth (errors, recall, NYU curve).",
    ),
    "export": (
        "hpe_cli.cli.export",
        "Export a pose sequence to BVH (animation), CSV or JSON.",
    ),
    "info": ("hpe_cli.cli.info", "Show what the tool sees in a capture."),
    "record": ("hpe_cli.cli.record", "Record depth from a Kinect v1 (libfreenect) into a capture."),
    "render": ("hpe_cli.cli.render", "Draw poses over a capture's depth (PNG folder or .mp4)."),
    "synth": ("hpe_cli.cli.synth", "Render a synthetic Kinect capture with ground truth."),
    "track": ("hpe_cli.cli.track", "Track the hand in a capture into an HDF5 pose sequence."),
}


class _StderrFormatter(logging.Formatter):
    def format(self, record: logging.LogRecord) -> str:
        level = "warning" if record.levelno >= logging.WARNING else "notice"
        if record.levelno >= logging.ERROR:
            level = "error"
        return f"hpe: {level}: {record.getMessage()}"


def setup_logging() -> None:
    """Notices and warnings to stderr, one line each (a command's --quiet raises the level to
    warnings, cli/options.py)."""
    log = logging.getLogger("hpe")
    log.handlers.clear()
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(_StderrFormatter())
    log.addHandler(handler)
    log.setLevel(logging.INFO)
    log.propagate = False


def _usage_line(e: click.UsageError) -> str:
    """A click usage error as the tool's one error line: the command, what is wrong, and
    where the help is."""
    msg = " ".join(e.format_message().split())
    path = e.ctx.command_path if e.ctx is not None else "hpe"
    return f"hpe: error: {path}: {msg} (see '{path} --help')"


class HpeGroup(click.Group):
    def main(self, args=None, prog_name=None, complete_var=None, standalone_mode=True, **extra):
        """Every failure ends in one line on stderr, `hpe: error: …`, and the exit codes of
        docs/errors.md; `hpe --debug …` (or HPE_DEBUG=1) shows the traceback of an unexpected
        error instead."""
        argv = list(sys.argv[1:] if args is None else args)
        debug = "--debug" in argv[: argv.index("--")] if "--" in argv else "--debug" in argv
        debug = debug or os.environ.get("HPE_DEBUG", "") not in ("", "0")
        try:
            rv = super().main(argv, prog_name, complete_var, standalone_mode=False, **extra)
        except click.UsageError as e:
            click.echo(_usage_line(e), err=True)
            code = 2
        except click.ClickException as e:
            click.echo(f"hpe: error: {' '.join(e.format_message().split())}", err=True)
            code = e.exit_code
        except click.Abort:
            click.echo("hpe: interrupted (SIGINT)", err=True)
            code = 130
        except Exception as e:
            if debug:
                raise
            what = " ".join(str(e).split()) or "no message"
            click.echo(
                f"hpe: error: internal error ({type(e).__name__}: {what}); this is a bug: "
                "run again with --debug and report the traceback",
                err=True,
            )
            code = 1
        else:
            code = rv if isinstance(rv, int) else 0
        if not standalone_mode:
            return code
        sys.exit(code)

    def list_commands(self, ctx: click.Context) -> list[str]:
        return sorted(COMMANDS)

    def get_command(self, ctx: click.Context, name: str) -> click.Command | None:
        if name not in COMMANDS:
            return None
        module = importlib.import_module(COMMANDS[name][0])
        return module.command

    def format_commands(self, ctx: click.Context, formatter: click.HelpFormatter) -> None:
        rows = [(name, COMMANDS[name][1]) for name in self.list_commands(ctx)]
        with formatter.section("Commands"):
            formatter.write_dl(rows)

    def invoke(self, ctx: click.Context):
        try:
            return super().invoke(ctx)
        except HpeError as e:
            click.echo(f"hpe: error: {e}", err=True)
            ctx.exit(getattr(e, "exit_code", 2))
        except Interrupted as e:
            click.echo(f"hpe: interrupted ({e.name})", err=True)
            ctx.exit(e.exit_code)
        except KeyboardInterrupt:
            click.echo("hpe: interrupted (SIGINT)", err=True)
            ctx.exit(130)


@click.group(cls=HpeGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="hpe")
@click.option(
    "--debug",
    is_flag=True,
    help="Show the traceback of an unexpected error (for a bug report); also HPE_DEBUG=1.",
)
def cli(debug: bool) -> None:
    """Hand pose estimation from Kinect depth captures.

    Turns depth captures (folders of depth images, NYU PNGs, fakenect recordings, HDF5)
    into 3D hand-pose sequences (HDF5) and animations (BVH). Units are metres in camera
    coordinates (x right, y down, z forward) unless a name says otherwise.
    """
    setup_logging()
    signals.install()
