"""The `maple-rl` command itself: --version, --help, and how input errors and internal errors end."""

from __future__ import annotations

import importlib.metadata
import io
import json
import re
import subprocess
import sys

import pytest

from maple_rl.cli.main import main
from maple_rl.training.config import config_fields

COMMANDS = ["train", "eval", "export", "sweep", "report", "solve", "render", "demos", "gestures", "bench"]


def one_line_error(capsys: pytest.CaptureFixture[str]) -> str:
    """The captured stderr, checked to be exactly one `maple-rl: error: ...` line."""
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and err.startswith("maple-rl: error: "), err
    return err


def test_version_is_the_installed_packages(capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["--version"])
    assert exit_info.value.code == 0
    assert capsys.readouterr().out.strip() == f"maple-rl {importlib.metadata.version('maple-rl')}"


def test_help_describes_maple_rl_and_lists_every_subcommand(capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["--help"])
    assert exit_info.value.code == 0
    out = capsys.readouterr().out
    assert "hybrid SAC over parameterized" in out and "SUBCOMMANDS" not in out
    listed = [line.split()[0] for line in out.splitlines() if line.startswith("    ")]
    assert listed == COMMANDS


def test_train_help_lists_every_config_field(capsys):
    with pytest.raises(SystemExit):
        main(["train", "--help"])
    out = " ".join(capsys.readouterr().out.split())  # the list is wrapped
    sections = {name.rpartition(".")[0] for name in config_fields()} - {""}
    assert all(f"{section}.* (" in out for section in sections)
    assert all(re.search(rf"[ (]{name.rpartition('.')[2]}[,).]", out) for name in config_fields())


def test_malformed_config_json_on_resume_names_the_file(tmp_path, capsys):
    run_dir = tmp_path / "run"
    run_dir.mkdir()
    (run_dir / "config.json").write_text('{"seed": 1,')
    assert main(["train", "--resume", str(run_dir)]) == 2
    err = one_line_error(capsys)
    assert f"{run_dir / 'config.json'} is not valid JSON" in err

    (run_dir / "config.json").write_text(json.dumps({"seed": 1, "env": {"tsk": "lift"}}))
    assert main(["train", "--resume", str(run_dir)]) == 2
    err = one_line_error(capsys)
    assert f"{run_dir / 'config.json'}: unknown config field 'env.tsk'" in err and "env.task" in err

    (run_dir / "config.json").write_text(json.dumps({"epochs": "many"}))
    assert main(["train", "--resume", str(run_dir)]) == 2
    assert "epochs must be int, got 'many'" in one_line_error(capsys)

    assert main(["train", "--resume", str(tmp_path / "nowhere")]) == 2
    assert "nowhere is not a maple-rl run directory" in one_line_error(capsys)


def test_unknown_set_field_is_one_line_naming_it_and_writes_nothing(tmp_path, capsys):
    out = tmp_path / "runs"
    args = ["train", "--task", "toy_point", "--preset", "smoke", "--out", str(out)]
    assert main([*args, "--set", "sac.gama=0.9"]) == 2
    err = one_line_error(capsys)
    assert "unknown config field 'sac.gama'" in err and "sac.gamma" in err
    assert main([*args, "--set", "env.clutter=lots"]) == 2
    assert "env.clutter must be one of none, low, high, got 'lots'" in one_line_error(capsys)
    assert not out.exists()


@pytest.mark.parametrize(
    "grid, message",
    [
        ("sac.hiden_size=16,32", "unknown config field 'sac.hiden_size'"),
        ("sac.hidden_size=16,oops", "run toy_point__sac.hidden_size=oops__s0: sac.hidden_size must be int"),
    ],
)
def test_sweep_with_a_bad_grid_field_or_value_starts_no_run(tmp_path, capsys, grid, message):
    sweep_dir = tmp_path / "sweep"
    args = ["sweep", "--tasks", "toy_point", "--grid", grid, "--seeds", "1", "--preset", "smoke"]
    assert main([*args, "--out", str(sweep_dir)]) == 2
    assert message in one_line_error(capsys)
    assert not sweep_dir.exists()


def test_an_internal_error_keeps_its_traceback(tmp_path):
    # A ValueError that is no UserError is a bug: the CLI does not shorten it to one line.
    script = (
        "import sys\n"
        "import maple_rl.cli.render as render\n"
        "def broken(*args, **kwargs):\n"
        "    raise ValueError('an internal bug')\n"
        "render.initial_scene = broken\n"
        "from maple_rl.cli.main import main\n"
        f"sys.exit(main(['render', 'lift', '--out', {str(tmp_path / 'scene.png')!r}]))\n"
    )
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=300)
    assert done.returncode == 1
    assert "Traceback" in done.stderr and "ValueError: an internal bug" in done.stderr
    assert "maple-rl: error" not in done.stderr


class Terminal(io.StringIO):
    """A stderr that says it is a terminal, as an interactive shell's is."""

    def isatty(self) -> bool:
        return True


def test_evaluation_and_demos_show_progress_bars_on_a_terminal_and_keep_stdout_clean(
    smoke_lift_run, tmp_path, capsys, monkeypatch
):
    evaluate = ["eval", str(smoke_lift_run), "--episodes", "2", "--json"]
    assert main(evaluate) == 0
    piped = capsys.readouterr()
    assert piped.err == "" and json.loads(piped.out)["num_episodes"] == 2  # no bar into a log file
    terminal = Terminal()
    monkeypatch.setattr(sys, "stderr", terminal)
    assert main(evaluate) == 0
    assert json.loads(capsys.readouterr().out)["num_episodes"] == 2
    assert "0/2 [" in terminal.getvalue() and "episode/s" in terminal.getvalue()
    assert main(["demos", "lift", "--episodes", "1", "--out", str(tmp_path / "demos.hdf5"), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["demos"] == 1
    assert "0/1 [" in terminal.getvalue() and "demo/s" in terminal.getvalue()
