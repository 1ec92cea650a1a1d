"""Outputs are checked before any work: an unwritable --trace, --rrd, --results, --out or report
DIR is refused at once, naming the option and the path; `warpcat --version`."""

import subprocess
import sys

import pytest

from warpcat import __version__
from warpcat.cli.main import main

NOT_WRITABLE = "/proc/warpcat-no-such"  # no file can be made under /proc, even by root


@pytest.fixture
def no_work(monkeypatch):
    """Fail the test if a simulation starts."""

    def refuse(*a, **k):
        raise AssertionError("the run started before its outputs were checked")

    import warpcat.dynamics.batch as batch

    monkeypatch.setattr(batch, "run_batch", refuse)


@pytest.mark.parametrize(
    "argv,option",
    [
        (["run", "--trace", "/no/such/dir/x.csv"], "--trace"),
        (["run", "--rrd", "/no/such/dir/x.rrd"], "--rrd"),
        (["run", "--rrd", "."], "--rrd"),
        (["run", "--trace", NOT_WRITABLE + "/x.csv"], "--trace"),
        (["validate", "--results", NOT_WRITABLE], "--results"),
        (["validate", "--results", __file__], "--results"),
        (["sweep", "sweeps/en50318.toml", "--out", NOT_WRITABLE], "--out"),
        (["sweep", "sweeps/en50318.toml", "--out", __file__], "--out"),
        (["report", NOT_WRITABLE], "DIR"),
        (["formfind", "--out", "/no/such/dir/d.toml"], "--out"),
        (["view", "a.rrd", "--out", "/no/such/dir/m.rrd"], "--out"),
    ],
)
def test_an_unwritable_output_is_refused_before_the_work(argv, option, no_work, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    path = argv[argv.index(option) + 1] if option in argv else argv[1]
    assert err.startswith(f"warpcat: error: {option} = '{path}'") and "Traceback" not in err


def test_version_names_the_version_and_the_commit():
    out = subprocess.run([sys.executable, "-m", "warpcat.cli", "--version"], capture_output=True, text=True)
    assert out.returncode == 0 and out.stdout.startswith(f"warpcat {__version__}")
    from warpcat.publish.results import git_commit

    commit = git_commit()
    if commit:  # a checkout
        assert f"(commit {commit.removesuffix('-dirty')}" in out.stdout
