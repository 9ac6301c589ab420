"""Every study at CI fidelity, and every report artefact built from those runs (so none of them rots)."""
import math
import re
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from sphstudy import report
from sphstudy.config import validate
from sphstudy.studies import FIDELITIES, load_studies

STAGES = {"kernel", "alpha", "viscosity", "beta", "lam", "domain", "resolution", "reynolds", "stability"}


def test_every_stage_has_a_study_with_valid_cases():
    studies = load_studies()
    assert STAGES <= set(studies)
    for study in studies.values():
        for fidelity in FIDELITIES:
            cases = study.cases(fidelity)
            assert cases, (study.name, fidelity)
            for cfg in cases:
                validate(cfg)  # raises on a bad value
        assert len(study.cases("paper")) >= len(study.cases("ci"))


def test_paper_fidelity_is_the_paper_setup():
    studies = load_studies()
    kernel_cases = studies["kernel"].cases("paper")
    assert {c["kernel"] for c in kernel_cases} == {"quadratic", "cubic", "wendland", "quintic"}
    base = kernel_cases[-1]
    assert (base["re"], base["side"], base["resolution"], base["alpha"], base["beta"], base["lam"]) == (
        60.0, 8.0, 30, 1.1, 0.07, 10.0)
    sides = sorted(c["side"] for c in studies["domain"].cases("paper") if c["domain"] == "square" and c["re"] == 60)
    assert sides == [5.0, 8.0, 11.0, 16.0, 21.0, 26.0]


@pytest.fixture(scope="module")
def ci_root(tmp_path_factory):
    return tmp_path_factory.mktemp("ci_runs")


@pytest.mark.parametrize("artefact", report.ARTEFACTS)
def test_artefact_builds_at_ci_fidelity(artefact, ci_root, tmp_path):
    """Each table has a row per CSV row in its Markdown, some finished run, and a finite Cd on every
    finished row; each figure is a readable image with something drawn on it.  The ci runs have no
    ladder of three resolutions, so the Pareto chart gets a reference table for their geometries."""
    reference = None
    if artefact == "pareto":
        from sphstudy.studies import load_studies

        geometries = {(float(c.get("re", 60.0)), c.get("domain", "square"), float(c.get("side", 8.0)),
                       float(c.get("shift", 0.0))) for st in load_studies().values() for c in st.cases("ci")}
        table = tmp_path / "reference.csv"
        pd.DataFrame(sorted(geometries), columns=["re", "domain", "side", "shift"]).assign(cd=2.0).to_csv(table)
        reference = str(table)
    paths = report.build(artefact, "ci", ci_root, reference_file=reference)
    assert paths
    for path in paths:
        if path.suffix == ".md":
            frame = pd.read_csv(path.with_suffix(".csv"))
            assert len(frame) >= 1
            rows = [line for line in path.read_text().splitlines() if line.startswith("|")]
            assert len(rows) == len(frame) + 2, path  # header and rule, then one line per row
            if "status" in frame:
                ok = frame[frame.status == "ok"]
                assert len(ok) >= 1, (path, set(frame.status))
                if "cd" in frame:
                    assert ok.cd.map(math.isfinite).all(), path
        else:
            assert path.suffix == ".png", path
            from matplotlib.image import imread

            image = imread(path)
            assert image.ndim == 3 and min(image.shape[:2]) >= 200, (path, image.shape)
            assert image[..., :3].std() > 0.01, path  # not a blank canvas


def test_table1_puts_paper_values_beside_ours(ci_root):
    report.build("table1", "ci", ci_root)
    frame = pd.read_csv(ci_root / "report" / "ci" / "table1.csv")
    morris = frame.set_index("viscosity").loc["morris"]
    assert morris.cd_paper == 1.79 and morris.cd_viscous_paper == 0.52
    assert math.isfinite(morris.cd)
    assert morris["cd_diff_%"] == pytest.approx(100 * (morris.cd - 1.79) / 1.79)


def test_table3_is_computed_from_the_ladder():
    frame = pd.DataFrame({"re": [20.0] * 4 + [60.0] * 3, "resolution": [10, 20, 30, 40, 10, 20, 30],
                          "cd": [2.4, 2.2, 2.17, 2.165, 1.9, 1.7, 1.6], "status": ["ok"] * 7})
    table = report.table3_frame(frame, tol=0.02).set_index("re")
    assert table.loc[20.0, "resolution"] == 20  # |2.2 - 2.17| / 2.17 < 2 %
    assert math.isnan(table.loc[60.0, "resolution"])  # not converged on this ladder
    assert table.loc[20.0, "resolution_paper"] == 30
    # a ladder that holds for one step and then moves again has not converged there
    jumping = pd.DataFrame({"re": [200.0] * 4, "resolution": [8, 12, 16, 20], "cd": [0.995, 1.003, 1.139, 1.142],
                            "status": ["ok"] * 4})
    assert report.table3_frame(jumping, tol=0.02).set_index("re").loc[200.0, "resolution"] == 16
    # a failed rung is reported, not silently dropped; an Re with no finished rung still gets its row
    failing = pd.concat([frame, pd.DataFrame({"re": [60.0, 200.0], "resolution": [40, 10], "cd": [math.nan] * 2,
                                              "status": ["unstable"] * 2, "reason": ["clumping: x", "density: y"],
                                              "t_fail": [7.25, 3.0]})])
    table = report.table3_frame(failing, tol=0.02).set_index("re")
    assert table.loc[60.0, "failed"] == "40: clumping at t* 7.2"
    assert table.loc[200.0, "failed"] == "10: density at t* 3.0"
    assert table.loc[200.0, "ladder"] == "" and math.isnan(table.loc[200.0, "resolution"])


def test_pareto_front_is_non_dominated():
    df = pd.DataFrame({"study": ["a"] * 4, "kernel": ["quintic"] * 4, "viscosity": ["morris"] * 4,
                       "alpha": [1.1] * 4, "beta": [0.07] * 4, "lam": [10.0] * 4, "domain": ["square"] * 4,
                       "side": [8.0] * 4, "shift": [0.0] * 4, "resolution": [10, 20, 30, 12], "re": [60.0] * 4,
                       "cd": [2.2, 1.9, 1.8, 2.5], "status": ["ok"] * 4, "wall_s": [1.0, 4.0, 20.0, 2.0],
                       "threads": [1] * 4, "particle_steps": [1, 4, 20, 2]})
    frame = report.pareto_frame(df)
    front = frame[frame.pareto]
    assert set(front.resolution) == {10, 20, 30}  # D/dx 12 is dearer and worse than D/dx 10
    assert (frame.levels == 1).all()  # runs without the column are on one lattice
    refined = report.pareto_frame(df.assign(refinement_levels=[1, 1, 1, 2]))
    assert refined.set_index("resolution").loc[12, "levels"] == 2
    # the reference is the geometry's own converged Cd: the Richardson limit of its finest ladder
    _, limit = report.richardson([10, 20, 30, 12], [2.2, 1.9, 1.8, 2.5])
    row = frame.set_index("resolution").loc[30]
    assert row.source.startswith("Richardson limit") and row.error == pytest.approx(abs(1.8 - limit))
    assert 1.6 < limit < 1.8
    # a user's table takes precedence; another geometry without a ladder or a table has no reference
    user = pd.DataFrame({"re": [60.0], "domain": ["square"], "side": [8.0], "shift": [0.0], "cd": [1.5],
                         "source": ["converged elsewhere"]})
    other = df.iloc[:1].assign(side=16.0)
    frame = report.pareto_frame(pd.concat([df, other]), user)
    assert set(frame.side) == {8.0} and (frame.reference == 1.5).all()
    assert frame.set_index("resolution").loc[30].error == pytest.approx(0.3)


def test_the_cheapest_run_within_one_percent_is_named():
    df = pd.DataFrame({"study": ["a"] * 4, "kernel": ["quintic"] * 4, "viscosity": ["morris"] * 4,
                       "alpha": [1.1] * 4, "beta": [0.07] * 4, "lam": [10.0] * 4, "domain": ["square"] * 4,
                       "side": [8.0] * 4, "shift": [0.0] * 4, "resolution": [10, 20, 30, 40], "re": [60.0] * 4,
                       "cd": [1.60, 1.512, 1.495, 1.502], "status": ["ok"] * 4, "wall_s": [1.0, 4.0, 20.0, 3.0],
                       "threads": [1, 1, 1, 2], "particle_steps": [1, 4, 20, 9],
                       "refinement_levels": [1, 1, 1, 3]})
    user = pd.DataFrame({"re": [60.0], "domain": ["square"], "side": [8.0], "shift": [0.0], "cd": [1.50],
                         "source": ["converged elsewhere"]})
    frame = report.pareto_frame(df, user)
    # within 1 % of 1.50: D/dx 20 (+0.8 %, 4 core-s), 30 (-0.3 %, 20) and the refined 40 (+0.13 %, 6 core-s on two
    # threads); D/dx 10 is cheapest of all but 6.7 % off
    best = report.cheapest_within(frame)
    assert best.resolution == 20 and best.core_s == 4.0
    assert report.cheapest_within(frame, tol=0.005).resolution == 40
    assert report.cheapest_within(frame, tol=0.001) is None
    from sphstudy.report.tables import cheapest_note

    assert "D/dx 20" in cheapest_note(frame) and "4 core-seconds" in cheapest_note(frame)
    assert "3 levels" in cheapest_note(frame, 0.005) and "6 core-seconds" in cheapest_note(frame, 0.005)
    assert cheapest_note(frame, 0.001) == "No run lies within 0.1 % of its reference."


def test_pareto_reference_needs_a_ladder_in_its_asymptotic_range():
    """A ladder converged within its noise (changes of 0.5 %, alternating) is its own reference at its
    finest rung; a ladder still climbing at a low order gives no reference, although Richardson would
    extrapolate it far beyond its finest rung."""
    def ladder(re, resolutions, values):
        n = len(values)
        return pd.DataFrame({"study": ["a"] * n, "kernel": ["quintic"] * n, "viscosity": ["takeda"] * n,
                             "alpha": [1.1] * n, "beta": [0.07] * n, "lam": [10.0] * n, "domain": ["square"] * n,
                             "side": [8.0] * n, "shift": [0.0] * n, "resolution": resolutions, "re": [re] * n,
                             "cd": values, "status": ["ok"] * n})

    noisy = ladder(60.0, [8, 12, 16, 20], [1.663, 1.828, 1.818, 1.825])
    climbing = ladder(200.0, [8, 12, 16, 20], [0.995, 1.003, 1.139, 1.228])
    refs = report.geometry_references(pd.concat([noisy, climbing]))
    _, far = report.richardson([8, 12, 16, 20], [0.995, 1.003, 1.139, 1.228])
    assert abs(far - 1.228) > 2 * (1.228 - 1.139)  # the extrapolation the reference must not take
    assert (200.0, "square", 8.0, 0.0) not in refs
    cd, source = refs[(60.0, "square", 8.0, 0.0)]
    assert cd == 1.825 and source.startswith("D/dx 20 of quintic/takeda")


def test_failure_classes():
    assert report.failure_class("ok", "steady") == "ok"
    assert report.failure_class("unstable", "clumping: smallest fluid pair distance 0.05 dx < 0.1") == "clumping"
    assert report.failure_class("unstable", "nan: non-finite force") == "nan"


def test_boundary_table_tells_the_wall_and_outlet_options_apart(ci_root):
    report.build("boundary", "ci", ci_root)
    frame = pd.read_csv(ci_root / "report" / "ci" / "boundary.csv")
    pairs = set(zip(frame.body_density, frame.outflow_density, strict=True))
    assert pairs == {("continuity", "frozen"), ("fluid_average", "rho0")}


def test_no_run_builds_from_finished_runs_only(tmp_path, capsys):
    """--no-run computes nothing: on an empty root the table lists every run as missing."""
    assert report.main(["table1", "--fidelity", "ci", "--root", str(tmp_path), "--no-run"]) == 0
    assert "not finished" in capsys.readouterr().out
    assert not (tmp_path / "runs").exists() or not any((tmp_path / "runs").iterdir())
    frame = pd.read_csv(tmp_path / "report" / "ci" / "table1.csv")
    assert set(frame.status) == {"missing"}


def test_richardson_recovers_a_known_limit_and_order():
    for ladder in ([20, 30, 45], [8, 12, 16], [10, 20, 30, 40]):
        values = [1.73 + 40.0 / n**2 for n in ladder]
        order, limit = report.richardson(ladder, values)
        assert order == pytest.approx(2.0, rel=1e-6) and limit == pytest.approx(1.73, rel=1e-9)
    # oscillatory (non-monotone) or divergent ladders claim no limit
    assert all(math.isnan(v) for v in report.richardson([20, 30, 45], [1.8, 1.9, 1.85]))
    assert all(math.isnan(v) for v in report.richardson([20, 30, 45], [1.80, 1.82, 1.86]))
    assert all(math.isnan(v) for v in report.richardson([30, 45], [1.8, 1.82]))


def test_convergence_frame_compares_each_rung_with_the_coarser_one():
    df = pd.DataFrame({"viscosity": ["takeda"] * 3, "resolution": [45, 20, 30],
                       "cd_window": [1.76, 1.90, 1.80], "cd_viscous_window": [0.50, 0.52, 0.51],
                       "max_density_error_window": [0.05] * 3, "fluid_count_change_%": [-2.0] * 3,
                       "cd": [math.nan] * 3, "cd_before_fail": [1.9] * 3,
                       "status": ["unstable"] * 3, "reason": ["density: x"] * 3, "stop_rule": ["density"] * 3,
                       "t_fail": [21.0, 28.0, 21.0], "t_stop": [21.0, 28.0, 21.0], "wall_s": [1.0] * 3})
    rows, extrapolated = report.convergence_frame(df)
    takeda = rows[rows.viscosity == "takeda"].set_index("resolution")
    assert list(takeda.index) == [20, 30, 45]
    assert math.isnan(takeda.loc[20, "change_from_coarser_%"])
    assert takeda.loc[45, "change_from_coarser_%"] == pytest.approx(100 * (1.76 - 1.80) / 1.80)
    assert takeda.loc[30, "ended"] == "unstable at t* 21.0 (density)"
    assert takeda.loc[30, "cd_window_vs_paper_%"] == pytest.approx(100 * (1.80 - 1.73) / 1.73)
    row = extrapolated.set_index("viscosity").loc["takeda"]
    assert row.ladder == "20 30 45" and 1.6 < row.cd_extrapolated < 1.76  # 1.90, 1.80, 1.76 converge from above
    assert math.isnan(extrapolated.set_index("viscosity").loc["morris", "cd_extrapolated"])  # no rungs


def test_the_ablation_flips_one_piece_and_keeps_the_rest_of_its_bundle():
    """Each ablation variant is its bundle with one piece from the other: the modern side keeps the shift less its
    mean (the bundle's own numerics), the paper side takes it with the shift; a paper run without the paper's
    background pressure says so in its label."""
    from sphstudy.report.ablation import ablation_label
    from sphstudy.studies import load_studies

    ablation = load_studies()["ablation"]
    by_flip = {}
    for case in ablation.cases("quick"):
        numerics = case.get("numerics", {})
        by_flip[(case["wall"], case["regularisation"], case["beta"], case["integrator"])] = numerics
    assert by_flip[("adami", "shift", 0.0, "kdk")]["shift_mean"] == "removed"  # the modern bundle itself
    assert by_flip[("paper", "shift", 0.07, "paper")]["shift_mean"] == "removed"  # paper + the bundle's shift
    assert by_flip[("adami", "none", 0.0, "kdk")]["shift_mean"] == "removed"  # the bundle less its shift
    assert "shift_mean" not in by_flip[("paper", "none", 0.07, "paper")]  # the paper scheme
    paper = {"wall": "paper", "open_boundary": "paper", "density": "paper", "integrator": "paper",
             "start": "impulsive", "regularisation": "none"}
    assert ablation_label(dict(paper, beta=0.07)) == "paper"
    assert ablation_label(dict(paper, beta=0.0)) == "paper, beta=0"
    assert ablation_label(dict(paper, wall="adami", beta=0.0)) == "paper+wall, beta=0"


def test_the_channel_ablation_is_the_channel_benchmark_case_and_judged_on_its_drag():
    """The 2D-1 ablation's modern bundle is the channel study's 2D-1 run at h/dx 1.3 (one run, one hash); each
    variant keeps the packed start, which its label leaves out as shared by the case; its reference is the
    benchmark's Cd."""
    import pandas as pd

    from sphstudy.report.ablation import ablation_references, without_shared_options
    from sphstudy.report.context import case_hash
    from sphstudy.studies import load_studies

    studies = load_studies()
    cases = studies["ablation_channel"].cases("quick")
    assert len(cases) == len(studies["ablation"].cases("quick"))
    assert all(c["numerics"]["fluid_start"] == "relaxed" and c["scene"] == "channel" for c in cases)
    benchmark = [c for c in studies["channel"].cases("quick") if c["alpha"] == 1.3 and c["resolution"] == 10]
    assert case_hash(cases[1]) == case_hash(benchmark[0])
    assert without_shared_options(["fluid_start=relaxed", "modern, fluid_start=relaxed",
                                   "modern-wall, c_visc=0.025, fluid_start=relaxed"]) == [
        "paper", "modern", "modern-wall, c_visc=0.025"]
    assert without_shared_options(["modern, fluid_start=relaxed"]) == ["modern, fluid_start=relaxed"]
    assert without_shared_options(["fluid_start=relaxed, beta=0", "modern, fluid_start=relaxed"]) == [
        "paper, beta=0", "modern"]
    runs = pd.DataFrame([{"run": "a", "scene": "channel", "re": 20.0, "domain": "square", "side": 8.0, "shift": 0.0,
                          "status": "ok", "cd": 5.6, "resolution": 10, "kernel": "quintic"}])
    ref, source = ablation_references(runs)["a"]
    assert 5.57 <= ref <= 5.59 and "Schaefer" in source


def test_method_variant_names_the_options_away_from_the_paper():
    """The paper's method is the config.Numerics defaults: a default run is 'paper' whatever value
    keeps its hash (force_sampling's implicit value is 'instant', its default 'interval_mean')."""
    from sphstudy.config import Numerics
    from sphstudy.store import IMPLICIT_DEFAULTS

    defaults = Numerics()
    paper_row = {key: getattr(defaults, key) for section, key in IMPLICIT_DEFAULTS if section == "numerics"}
    assert paper_row["force_sampling"] == "interval_mean"
    assert report.method_variant(paper_row) == "paper"
    assert report.method_variant({}) == "paper"  # options absent: at their defaults
    assert report.method_variant(dict(paper_row, surface_clearance=0.25)) == "surface_clearance=0.25"
    assert report.method_variant(dict(paper_row, force_sampling="instant")) == "force_sampling=instant"
    assert report.method_variant(dict(paper_row, body_density="fluid_average", outflow_density="rho0")) == (
        "body_density=fluid_average, outflow_density=rho0")
    assert report.method_variant(dict(paper_row, shift_coef=16)) == "paper"  # 16 and 16.0 are one value
    modern = {"wall": "adami", "open_boundary": "characteristic", "density": "delta", "integrator": "kdk",
              "start": "ramp", "regularisation": "shift", "beta": 0.0, "shift_mean": "removed"}
    assert report.method_variant(dict(paper_row, **modern, delta_form="antuono")) == "modern"  # the bundle's own
    assert report.method_variant(dict(paper_row, **dict(modern, shift_mean="kept"), delta_form="antuono")) == (
        "modern, shift_mean=kept")
    assert report.method_variant(dict(paper_row, **dict(modern, beta=0.07), delta_form="antuono")) == (
        "modern, beta=0.07")
    assert report.method_variant(dict(paper_row, **dict(modern, regularisation="none", shift_mean="kept"),
                                      delta_form="antuono")) == "modern-regularisation"  # no shift, no shift_mean
    assert report.method_variant(dict(paper_row, beta=0.02)) == "paper"  # the paper's beta study is the paper
    assert report.method_variant(dict(paper_row, **modern)) == "modern, delta_form=molteni"
    assert report.method_variant(dict(paper_row, **dict(modern, wall="paper"), delta_form="antuono")) == "modern-wall"
    assert report.method_variant(dict(paper_row, density="delta")) == "paper+density"
    # a piece set to a value of neither bundle says which: the transport velocity is not the paper's none
    tvf = dict(paper_row, **dict(modern, regularisation="tvf"), delta_form="antuono")
    assert report.method_variant(tvf) == "modern-regularisation=tvf"
    assert report.method_variant(dict(tvf, tvf_pb=8.0)) == "modern-regularisation=tvf, tvf_pb=8"
    assert report.method_variant(dict(paper_row, density="delta", surface_clearance=0.25)) == (
        "paper+density, surface_clearance=0.25")
    # a refined run names its levels; one level is the uniform lattice, as is a row without the column
    refined = dict(paper_row, **modern, delta_form="antuono", refinement_levels=np.int64(3))
    assert report.method_variant(refined) == "modern, refinement.levels=3"
    assert report.method_variant(dict(refined, refinement_levels=1)) == "modern"
    assert report.method_variant(dict(refined, refinement_levels=math.nan)) == "modern"


def test_summary_rows_of_default_runs_are_the_paper_method(tmp_path):
    """A default run's summary row (options read from its config) is labelled 'paper'; a row of a run
    file written without force_sampling ran with 'instant' and is labelled so."""
    import math as m

    import numpy as np

    from sphstudy import runfile
    from sphstudy import study as study_file
    from sphstudy.config import derive
    from sphstudy.run import SERIES, RunResult

    t = np.arange(0, 1.0001, 0.05)
    series = {k: np.ones(len(t)) for k in SERIES}
    series["t"] = t
    result = RunResult(series=series, status="ok", reason="t_end", t_stop=1.0, t_fail=m.nan, stop_rule="t_end",
                       wall_s=1.0, compile_s=0.1, particle_steps=10, steps=1, n_particles=1, threads=1, steady={})
    case = derive(dict(resolution=6, side=5.0, t_end=1.0))
    runfile.write_run(tmp_path / "runs" / "a", case, result)
    df = study_file.summary(study_file.collect(tmp_path)[0])
    assert report.method_variant(df.iloc[0]) == "paper"
    import netCDF4
    import yaml

    path = tmp_path / "runs" / "a" / "run.nc"
    config = yaml.safe_load(runfile.read_summary(path)["config_yaml"])
    del config["numerics"]["force_sampling"]
    with netCDF4.Dataset(path, "a") as nc:
        nc.config_yaml = yaml.safe_dump(config)
    df = study_file.summary(study_file.collect(tmp_path)[0])
    assert report.method_variant(df.iloc[0]) == "force_sampling=instant"


def test_set_overrides_every_case_and_bad_values_stop_first(tmp_path, capsys):
    """--set builds a study under a variant: other run hashes, the same study; a bad value stops
    before any compute and names the parameter."""
    assert report.main(["table1", "--fidelity", "ci", "--root", str(tmp_path), "--no-run"]) == 0
    plain = capsys.readouterr().out
    assert report.main(["table1", "--fidelity", "ci", "--root", str(tmp_path), "--no-run",
                        "--set", "numerics.force_sampling=instant"]) == 0
    variant = capsys.readouterr().out
    hashes = lambda text: set(re.findall(r"\b[0-9a-f]{12}\b", text))  # noqa: E731
    assert hashes(plain) and hashes(plain).isdisjoint(hashes(variant))
    assert report.main(["table1", "--fidelity", "ci", "--root", str(tmp_path), "--no-run",
                        "--set", "numerics.force_sampling=sometimes"]) == 2
    assert "numerics.force_sampling" in capsys.readouterr().err
    assert not (tmp_path / "runs").exists() or not any((tmp_path / "runs").iterdir())
    assert report.with_overrides({"numerics": {"a": 1, "b": 2}}, report.parse_override("numerics.b=3")) == {
        "numerics": {"a": 1, "b": 3}}


def test_a_scheme_override_keeps_the_parameters_a_study_sweeps():
    """``--set scheme=modern`` puts the bundle's beta 0 on every case but the beta study's and the stability map's
    beta panel, which keep their betas (else each would be one run); an explicit --set wins over both."""
    from sphstudy.report.context import ReportContext

    def betas(study, *texts):
        overrides = {}
        for text in texts:
            overrides = report.with_overrides(overrides, report.parse_override(text))
        ctx = ReportContext(Path("/nonexistent"), "quick", Path("/nonexistent"), run_missing=False,
                            overrides=overrides)
        return sorted({c["beta"] for c in ctx.cases(study)}), {c.get("wall", "paper") for c in ctx.cases(study)}

    assert betas("beta", "scheme=modern") == ([0.02, 0.07, 0.2, 0.5, 1.0], {"adami"})
    assert betas("stability", "scheme=modern") == ([0.0, 0.07], {"adami"})
    ctx = ReportContext(Path("/nonexistent"), "quick", Path("/nonexistent"), run_missing=False,
                        overrides=report.parse_override("scheme=modern"))
    # only the alpha x beta panel varies beta: the other panels (lam and EOS, kernels, Re) run at the bundle's 0
    assert sorted(c["alpha"] for c in ctx.cases("stability") if c["beta"] == 0.07) == [0.9, 1.0, 1.1]
    assert betas("kernel", "scheme=modern") == ([0.0], {"adami"})
    assert betas("beta", "beta=0.3", "scheme=modern") == ([0.3], {"adami"})
    assert betas("kernel") == ([0.07], {"paper"})


def test_an_override_that_rules_out_some_rungs_leaves_them_out_and_goes_on(tmp_path, capsys):
    """Three refinement levels fit Table 3's ladder from D/dx 20 (D/dx 10 cannot hold the blend around the body) and
    fit no rung of the channel, which Table 3 does not read: the report goes on and names the rungs it leaves out;
    a value no case takes still stops it before any compute."""
    args = ["table3", "--fidelity", "paper", "--root", str(tmp_path), "--no-run", "--set", "scheme=modern"]
    assert report.main([*args, "--set", "refinement.levels=3"]) == 0
    out = capsys.readouterr().out
    assert "a case left out under the overrides: refinement.radius" in out
    assert report.main([*args, "--set", "refinement.levels=0"]) == 2
    assert "refinement.levels" in capsys.readouterr().err
    assert not (tmp_path / "runs").exists() or not any((tmp_path / "runs").iterdir())


def test_one_context_collects_the_runs_once(ci_root, monkeypatch):
    """Every artefact of one build reads the run folders through one collection; the runs are
    collected again only after missing cases ran."""
    from sphstudy import study as study_file

    for artefact in ("table1", "table2"):  # every case of both studies finished, whatever ran before on this worker
        report.build(artefact, "ci", ci_root)
    calls = []
    collect = study_file.collect
    monkeypatch.setattr(study_file, "collect", lambda root: calls.append(root) or collect(root))
    ctx = report.ReportContext(ci_root, "ci", ci_root / "report" / "ci")
    first, _ = ctx.study_frame(["viscosity"])
    again, df = ctx.study_frame(["viscosity"])
    ctx.study_frame(["viscosity", "domain"])
    assert len(calls) == 1 and again is first and set(df.study) == {"viscosity"}
    df["cd"] = 0.0  # the caller's copy
    assert (ctx.study_frame(["viscosity"])[1].cd != 0.0).all()


def test_plot_cd_writes_a_png(tmp_path):
    import numpy as np
    from matplotlib.image import imread

    from sphstudy.cdplot import plot_cd

    t = np.linspace(0.0, 5.0, 50)
    series = {"t": t, "cd": 2.0 + np.sin(t), "cd_pressure": 1.5 + np.sin(t), "cd_viscous": 0.5 + 0 * t}
    path = tmp_path / "cd.png"
    plot_cd(path, series, "a title", window=(2.0, 4.0), cd=2.0)
    assert imread(path).ndim == 3 and not list(tmp_path.glob(".*tmp*"))


def test_the_stability_map_draws_one_marker_per_run(ci_root, monkeypatch):
    """At every fidelity the map places each of the study's runs on its panel (ci included)."""
    from matplotlib.axes import Axes

    from sphstudy.report.context import ReportContext
    from sphstudy.report.figures import stability_map

    report.build("stability", "ci", ci_root)
    drawn = []
    scatter = Axes.scatter
    monkeypatch.setattr(Axes, "scatter", lambda self, *a, **k: drawn.append(a) or scatter(self, *a, **k))
    ctx = ReportContext(ci_root, "ci", ci_root / "report" / "map", run_missing=False)
    stability_map(ctx)
    _, df = ctx.study_frame(["stability"])
    assert len(df) >= 2 and len(drawn) == len(df)


def test_publish_writes_results_with_both_schemes_and_small_figures(ci_root, tmp_path):
    """``--publish``: docs/results.md stamped with commit, machine, threads and date, Tables 1-3 with the paper
    and both schemes side by side, and every figure it links under 300 kB."""
    from sphstudy.report.publish import MAX_PNG_BYTES, publish

    stale = tmp_path / "docs" / "figures" / "modern-fig3.png"  # a figure the build does not write
    own = tmp_path / "docs" / "figures" / "sketch.png"  # not a name the build owns
    stale.parent.mkdir(parents=True)
    stale.write_bytes(b"old")
    own.write_bytes(b"mine")
    out = publish(ci_root, "ci", tmp_path / "docs", run_missing=True)
    assert not stale.exists() and own.exists()
    text = out.read_text()
    assert "commit" in text and "cores" in text and "Numba thread" in text and " UTC" in text
    assert "### Table 1" in text and "Cd paper scheme" in text and "Cd modern" in text
    links = re.findall(r"\]\((figures/[^)]+)\)", text)
    assert links and {"paper", "modern"} <= {link.split("/")[1].split("-")[0] for link in links}
    # a run that two studies share (at ci fidelity the viscosity study's first case is a domain case too)
    # is a row of each study's table
    table2 = text.split("### Table 2")[1].split("###")[0]
    assert len([line for line in table2.splitlines() if line.startswith("| 60 ")]) == 2
    # the ablation compares the schemes within itself: once, not once per scheme
    assert [link for link in links if link.endswith("-ablation.png")] == ["figures/both-ablation.png"]
    for link in links:
        size = (out.parent / link).stat().st_size
        assert 0 < size <= MAX_PNG_BYTES, (link, size)


def test_publish_adds_table1_at_the_paper_fidelity_from_finished_runs(ci_root, tmp_path, monkeypatch):
    """The published results carry Table 1 at the paper's fidelity beside the chosen one, built from finished
    runs only: each scheme's context is asked for the viscosity study without running it, and its rows land
    under their own heading, both schemes side by side."""
    from sphstudy.report import publish as pub
    from sphstudy.report.context import ReportContext

    asked = []

    class FinishedOnly(ReportContext):
        def __init__(self, root, fidelity, out, run_missing=True, overrides=None):
            asked.append((fidelity, run_missing, bool(overrides)))
            super().__init__(ci_root, "ci", out, run_missing=False, overrides=overrides)

    _, df = ReportContext(ci_root, "ci", tmp_path / "x", run_missing=True).study_frame(["viscosity"])
    monkeypatch.setattr(pub, "ReportContext", FinishedOnly)
    lines = pub.paper_fidelity_table1(ci_root, tmp_path)
    assert asked == [("paper", False, False), ("paper", False, True)]
    text = "\n".join(lines)
    assert text.startswith("### Table 1 at the paper's fidelity")
    rows = [line for line in lines if line.startswith("| ") and not line.startswith("| viscosity")]
    assert len(rows) == 4 and all(len(row.split("|")) == 8 for row in rows)
    morris = next(row for row in rows if row.startswith("| morris"))
    assert f"{float(df[df.viscosity == 'morris'].cd.iloc[0]):.3g}" in morris


def test_table3_does_not_compare_across_a_missing_rung():
    """Rungs 8 and 16 of the ladder 8, 12, 16 are not neighbours: with 12 missing or failed, no D/dx is
    chosen from them."""
    frame = pd.DataFrame({"re": [60.0] * 2, "resolution": [8, 16], "cd": [1.598, 1.613], "status": ["ok"] * 2})
    assert math.isnan(report.table3_frame(frame, ladders={60.0: [8, 12, 16]}).resolution.iloc[0])
    assert report.table3_frame(frame, ladders={60.0: [8, 16]}).resolution.iloc[0] == 8


def test_channel_frame_compares_each_rung_within_its_ladder(monkeypatch):
    """The channel table's change column compares a rung with the next coarser one of the same Re and h/dx:
    two h/dx ladders at Re 20 interleaved in D/dx must not be compared across."""
    from sphstudy.report import channel as channel_report

    cd = {("a", 10): 5.0, ("a", 20): 5.5, ("b", 10): 4.0, ("b", 15): 4.4, ("b", 20): 4.84}
    rows = [{"run": f"{ladder}{res}", "re": 20.0, "alpha": 1.1 if ladder == "a" else 1.3, "resolution": res,
             "cd": value, "cd_uncertainty": 0.01, "strouhal": math.nan, "status": "ok", "stop_rule": "mean: x",
             "t_stop": 20.0, "t_fail": math.nan, "reason": "", "wall_s": 1.0, "particle_steps": 1}
            for (ladder, res), value in cd.items()]
    monkeypatch.setattr(channel_report, "window_values",
                        lambda ds, run: {"cd_mean": math.nan, "cl": 0.0, "dp": 3.0, "cd_max": math.nan,
                                         "cl_max": math.nan})
    frame = channel_report.channel_frame(None, pd.DataFrame(rows)).set_index(["alpha", "resolution"])
    assert math.isnan(frame.loc[(1.1, 10), "cd_change_%"]) and math.isnan(frame.loc[(1.3, 10), "cd_change_%"])
    assert frame.loc[(1.1, 20), "cd_change_%"] == pytest.approx(100 * 0.5 / 5.5)
    assert frame.loc[(1.3, 15), "cd_change_%"] == pytest.approx(100 * 0.4 / 4.4)
    assert frame.loc[(1.3, 20), "cd_change_%"] == pytest.approx(100 * 0.44 / 4.84)
    assert frame.loc[(1.3, 20), "dp_change_%"] == 0.0
    assert frame["cd_reference"].eq(5.58).all()


def test_the_channel_note_names_the_cheapest_drag_within_one_percent(monkeypatch):
    from sphstudy.report import channel as channel_report

    runs = [(1.1, 10, 5.94, 100.0, 1), (1.3, 10, 5.613, 160.0, 1), (1.3, 15, 5.626, 300.0, 2),
            (1.3, 20, 5.582, 900.0, 1)]
    rows = [{"run": f"r{k}", "re": 20.0, "alpha": a, "resolution": res, "cd": cd, "cd_uncertainty": 0.01,
             "strouhal": math.nan, "status": "ok", "stop_rule": "mean: x", "t_stop": 20.0, "t_fail": math.nan,
             "reason": "", "wall_s": wall, "threads": threads, "particle_steps": 1}
            for k, (a, res, cd, wall, threads) in enumerate(runs)]
    monkeypatch.setattr(channel_report, "window_values",
                        lambda ds, run: {"cd_mean": math.nan, "cl": 0.0, "dp": 3.0, "cd_max": math.nan,
                                         "cl_max": math.nan})
    frame = channel_report.channel_frame(None, pd.DataFrame(rows))
    assert frame.set_index(["alpha", "resolution"]).loc[(1.3, 15), "core_s"] == 600.0  # wall seconds x threads
    # 5.94 is 6.5 % off; 5.613 (+0.6 %) at 160 core-seconds is the cheapest of the three within 1 %
    note = channel_report.cheapest_near_benchmark(frame)
    assert "D/dx 10, h/dx 1.3" in note and "160 core-seconds" in note and "5.613" in note
    assert "D/dx 20" in channel_report.cheapest_near_benchmark(frame, tol=0.001)
    assert channel_report.cheapest_near_benchmark(frame, tol=0.0001).startswith("No run at Re 20")


def test_dual_ladder_lets_h_fall_while_the_neighbour_count_grows():
    """The dual-convergence ladder (sphstudy.studies.dual_ladder): h = alpha dx falls and h/dx grows along it,
    h as dx^(1/2) for the default exponent; an exponent that would hold h or h/dx fixed is refused."""
    from sphstudy.studies import dual_ladder

    rungs = dual_ladder([10, 15, 20, 30], 1.3)
    h = [r["alpha"] / r["resolution"] for r in rungs]
    assert all(b < a for a, b in zip(h, h[1:], strict=False))
    assert all(b["alpha"] > a["alpha"] for a, b in zip(rungs, rungs[1:], strict=False))
    assert h[-1] / h[0] == pytest.approx((10 / 30) ** 0.5, rel=1e-3)
    for bad in (0.0, 1.0):
        with pytest.raises(ValueError, match="exponent"):
            dual_ladder([10, 20], 1.3, bad)
