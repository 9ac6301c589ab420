"""docs/extending.md's worked example: a study of one's own, from a folder outside the package, run and reduced."""
import math
from pathlib import Path

import pytest

from sphstudy.studies import STUDY_PATH_ENV, load_studies

USER_STUDY = '''
from sphstudy.studies import PAPER_BASE, Study

STUDY = Study(
    name="wake_length", section="beyond", title="Re 40 in boxes of growing side", parameter="side",
    base=dict(PAPER_BASE, re=40.0, resolution=20),
    sweeps=({"side": [8.0, 12.0, 16.0]},),
    quick=dict(resolution=12, t_end=30.0),
)
'''


def test_a_users_study_folder_joins_the_studies_and_its_runs_reduce(tmp_path, monkeypatch):
    from sphstudy.report.context import ReportContext

    folder = tmp_path / "my_studies"
    folder.mkdir()
    (folder / "wake_length.py").write_text(USER_STUDY)
    monkeypatch.setenv(STUDY_PATH_ENV, str(folder))
    studies = load_studies()
    assert "wake_length" in studies and "viscosity" in studies
    ctx = ReportContext(tmp_path / "results", "ci", tmp_path / "report")
    _, df = ctx.study_frame(["wake_length"])
    assert len(df) == 2 and (df.status == "ok").all() and df.cd.map(math.isfinite).all()


def test_a_users_study_may_not_take_another_ones_name(tmp_path, monkeypatch):
    folder = tmp_path / "mine"
    folder.mkdir()
    (folder / "clash.py").write_text(USER_STUDY.replace('"wake_length"', '"viscosity"'))
    monkeypatch.setenv(STUDY_PATH_ENV, str(folder))
    with pytest.raises(ValueError, match="viscosity"):
        load_studies()


def test_the_guide_shows_the_study_it_tests():
    text = (Path(__file__).resolve().parents[1] / "docs" / "extending.md").read_text()
    assert USER_STUDY.strip().splitlines()[-1] in text and 'name="wake_length"' in text
