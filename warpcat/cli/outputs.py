"""The output paths of a command, checked writable before the command's module is loaded (the
dispatcher's own check: light, no engine import)."""

from __future__ import annotations

from warpcat.checks import check_writable_dir, check_writable_file

OUTPUT_DIRS = {"sweep": ("out",), "optimise": ("out",), "report": ("campaign",)}
"""Per command, the options that name a directory written into (others name files)."""


def check_outputs(args) -> None:
    """Every output path of the command checked writable before anything runs (an error names
    the option and the path): --trace, --rrd, --results, --out, a campaign report's DIR."""
    dirs = OUTPUT_DIRS.get(args.command, ())
    for name in ("trace", "plot", "rrd", "out", "results", "campaign"):
        value = getattr(args, name, None)
        if not value:  # not asked for, or a default (sweep --rrd alone: DIR/campaign.rrd)
            continue
        if args.command in ("docs", "report") and name == "results" and not getattr(args, "campaign", None):
            continue  # `warpcat docs [--check]` reads the results files
        option = "DIR" if name == "campaign" else "--" + name
        if name == "results" or name in dirs:
            check_writable_dir(option, value)
        else:
            check_writable_file(option, value)
