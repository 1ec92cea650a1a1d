"""The dispatcher and its table of commands: `warpcat --help` imports no command module, every
command's help, `warpcat docs` (and the old form `warpcat report` without DIR), and publish/ as
a leaf that imports nothing of warpcat above it."""

import ast
import json
import subprocess
import sys
from pathlib import Path

import pytest

import warpcat.publish
from warpcat.cli import blocks
from warpcat.cli.main import COMMANDS, main
from warpcat.publish.results import RESULTS_DIR


def test_help_lists_every_command_without_importing_one():
    code = (
        "import contextlib, io, json, sys\n"
        "from warpcat.cli.main import main\n"
        "out = io.StringIO()\n"
        "with contextlib.redirect_stdout(out):\n"
        "    try:\n"
        "        main(['--help'])\n"
        "    except SystemExit as e:\n"
        "        code = e.code\n"
        "print(json.dumps({'code': code, 'help': out.getvalue(), 'modules': sorted(sys.modules)}))\n"
    )
    out = json.loads(subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout)
    assert out["code"] == 0
    for name, (_, help_line) in COMMANDS.items():
        assert f"    {name} " in out["help"] and help_line.split()[0] in out["help"]
    modules = out["modules"]
    commands = {f"warpcat.cli.{module}" for module, _ in COMMANDS.values()}
    assert "warpcat.cli.sweep" in commands and not commands & set(modules)
    assert "warp" not in modules and "warpcat.cli.blocks" not in modules


@pytest.mark.parametrize("name", list(COMMANDS))
def test_each_command_shows_its_options(name, capsys):
    with pytest.raises(SystemExit) as e:
        main([name, "--help"])
    assert e.value.code == 0
    out = capsys.readouterr().out
    assert out.startswith(f"usage: warpcat {name} [-h]") and "--help" in out


def test_a_command_without_its_options_is_refused_by_argparse(capsys):
    with pytest.raises(SystemExit) as e:
        main(["run", "--no-such-option"])
    assert e.value.code == 2
    assert "unrecognized arguments: --no-such-option" in capsys.readouterr().err


@pytest.fixture
def page(tmp_path):
    """A page with one generated block (validation-newmark) as results/ renders it, and a stale copy."""
    block = "validation-newmark"
    text = f"# A page\n\n<!-- results:{block} -->\n{blocks.render(block)}<!-- /results:{block} -->\n\nAfter.\n"
    good, stale = tmp_path / "good.md", tmp_path / "stale.md"
    good.write_text(text)
    stale.write_text(text.replace("\n<!-- /results", "an edited line\n<!-- /results"))
    return good, stale


def test_docs_check_fails_on_a_stale_block_and_docs_rewrites_it(page, capsys):
    good, stale = page
    assert main(["docs", "--check", "--page", str(good)]) == 0
    assert main(["docs", "--check", "--page", str(good), "--page", str(stale)]) == 1
    err = capsys.readouterr().err
    assert f"warpcat docs: {stale}: block 'validation-newmark' differs from" in err and str(good) not in err
    assert main(["docs", "--page", str(stale)]) == 0
    assert capsys.readouterr().out == f"{stale}: 1 block(s) rewritten: validation-newmark\n"
    assert stale.read_text() == good.read_text()
    assert main(["docs", "--check", "--page", str(stale)]) == 0


def test_docs_check_names_a_missing_results_file(page, tmp_path, capsys):
    good, _ = page
    assert main(["docs", "--check", "--page", str(good), "--results", str(tmp_path)]) == 2
    assert "validation-newmark.json" in capsys.readouterr().err


def test_the_old_form_report_without_dir_notes_docs_and_does_the_same(page, capsys):
    good, stale = page
    assert main(["report", "--check", "--page", str(good)]) == 0
    assert capsys.readouterr().err == "warpcat: note: `warpcat report` without DIR is now `warpcat docs`\n"
    assert main(["report", "--check", "--page", str(stale)]) == 1
    err = capsys.readouterr().err.splitlines()
    assert err[0] == "warpcat: note: `warpcat report` without DIR is now `warpcat docs`"
    assert err[1] == f"warpcat report: {stale}: block 'validation-newmark' differs from {RESULTS_DIR}"
    assert main(["report", "--page", str(stale)]) == 0
    assert stale.read_text() == good.read_text()


def test_every_block_of_the_pages_has_a_render_function():
    names = {n for p in blocks.pages() for n in blocks.block_names(p.read_text())}
    assert names <= set(blocks.BLOCKS)


def test_publish_imports_nothing_of_warpcat_above_it():
    """publish/ is a leaf: its modules import only errors, the version and publish itself."""
    allowed = {"warpcat.errors", "warpcat.publish"}
    for path in Path(warpcat.publish.__file__).parent.glob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0:
                if node.module == "warpcat":
                    assert {a.name for a in node.names} <= {"__version__"}, path
                    continue
                names = [node.module]
            else:
                assert not isinstance(node, ast.ImportFrom), f"{path}: relative import"
                continue
            for name in names:
                if name == "warpcat" or name.startswith("warpcat."):
                    assert any(name == a or name.startswith(a + ".") for a in allowed), f"{path}: {name}"
