"""The bench's whole-step cases (``--scenes``, ``--levels``): the refined stream is the uniform one's box with its
far field coarsened, so the two rows compare per particle-step."""
import pytest

from sphstudy.bench_scenes import scene_case
from sphstudy.scene import cylinder_scene


@pytest.mark.parametrize(("levels", "resolution", "size"), [(2, 20, 30000), (3, 20, 30000), (3, 40, 102400)])
def test_the_refined_bench_case_is_the_uniform_box_with_fewer_particles(levels, resolution, size):
    uniform = scene_case("stream", size, "modern_shift", "quintic", resolution=resolution)
    refined = scene_case("stream", size, "modern_shift", "quintic", levels, resolution)
    assert refined.config["side"] == uniform.config["side"]  # a multiple of 8 dx: every level tiles it
    assert refined.config["refinement"]["levels"] == levels and refined.config["resolution"] == resolution
    n_uniform = cylinder_scene(uniform).particles.n
    n_refined = cylinder_scene(refined).particles.n
    assert n_refined < 0.6 * n_uniform


def test_the_refined_channel_bench_case_is_the_uniform_channel_with_fewer_particles():
    from sphstudy.channel import channel_layout

    uniform = scene_case("channel", 30000, "modern_shift_mean", "quintic")
    refined = scene_case("channel", 30000, "modern_shift_mean", "quintic", 2)
    assert refined.config["channel"] == uniform.config["channel"]
    assert channel_layout(refined).particles.n < 0.6 * channel_layout(uniform).particles.n


def test_the_levels_of_a_scene_are_timed_in_turns_and_priced_against_the_uniform_one():
    from sphstudy.bench_scenes import time_scenes

    rows = time_scenes("stream", 3000, "modern", "quintic", steps=2, repeat=3, levels=[1, 2], threads=1)
    assert [r["levels"] for r in rows] == [1, 2] and rows[1]["N"] < rows[0]["N"]
    assert [r["threads"] for r in rows] == [1, 1]  # --threads reaches the scene rows too
    assert rows[0]["cost_vs_uniform"] == 1.0
    assert rows[1]["cost_vs_uniform"] > 0 and rows[1]["rate"] >= rows[1]["rate_median"] > 0
