"""The user's guide reads on a fresh clone: its two commands come first, it stays short, every link in it and
in docs/ resolves, and every command of its table parses (a run's overrides compose and validate, job by job
of a sweep; the report and collect commands run against an empty folder, building nothing)."""
import re
import shlex
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"


def table_commands() -> list[str]:
    """The commands in the first column of the README's command table."""
    out = []
    for line in README.read_text().splitlines():
        m = re.match(r"\| `(python [^`]+)` \|", line)
        if m:
            out.append(m.group(1))
    return out


def test_the_two_commands_come_first_and_the_guide_is_short():
    lines = README.read_text().splitlines()
    block = lines[lines.index("```bash") + 1: lines.index("```bash") + 3]
    assert lines.index("```bash") <= 3
    assert "pip install -e" in block[0] and "python -m sphstudy" in block[0] and "pytest" in block[1]
    assert len(lines) <= 120


@pytest.mark.parametrize("doc", [README, *sorted((ROOT / "docs").glob("*.md"))], ids=lambda p: p.name)
def test_every_link_resolves(doc):
    for target in re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", doc.read_text()):
        if re.match(r"[a-z]+://", target):
            continue
        assert (doc.parent / target).exists(), f"{doc.name} links to {target}, which does not exist"


def test_the_table_lists_the_commands_a_user_needs():
    commands = table_commands()
    for module in ("sphstudy", "sphstudy.collect", "sphstudy.report", "sphstudy.bench"):
        assert any(c.split()[2] == module for c in commands), module


@pytest.mark.parametrize("command", [c for c in table_commands() if c.split()[2] == "sphstudy"])
def test_each_run_command_of_the_table_composes_and_validates(command):
    from hydra import compose, initialize_config_dir

    from sphstudy.cli import conf_dir
    from sphstudy.config import validate
    from sphstudy.jobconfig import split
    from sphstudy.preflight import sweep_jobs

    args = [a for a in shlex.split(command)[3:] if a not in ("-m", "--multirun")]
    jobs = sweep_jobs(args)
    assert jobs
    with initialize_config_dir(config_dir=str(conf_dir()), version_base="1.3"):
        for job in jobs:
            validate(split(compose(config_name="config", overrides=job))[0])


@pytest.mark.parametrize("command", [c for c in table_commands() if c.split()[2] in ("sphstudy.report",
                                                                                    "sphstudy.collect")])
def test_each_report_and_collect_command_of_the_table_parses(command, tmp_path, capsys):
    from sphstudy import collect, report

    args = shlex.split(command)[3:]
    if command.split()[2] == "sphstudy.collect":
        (tmp_path / "results").mkdir()
        assert collect.main([str(tmp_path / "results")]) in (0, 1)
    else:
        assert report.main([*args, "--no-run", "--root", str(tmp_path)]) == 0
