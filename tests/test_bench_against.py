"""bench --against hands each tree's bench the command line less the options it sets itself."""
from sphstudy.bench_against import own_options_dropped


def test_the_options_against_sets_itself_are_dropped_with_their_values():
    argv = ["--sizes", "60000", "--against", "2a5647c", "--repeat", "3", "--rounds=4", "--json", "--schemes", "paper"]
    assert own_options_dropped(argv) == ["--sizes", "60000", "--schemes", "paper"]


def test_a_bench_without_schemes_gets_the_line_without_them():
    argv = ["--sizes", "60000", "--schemes", "paper", "modern", "--threads", "1"]
    assert own_options_dropped(argv, {"--schemes": -1}) == ["--sizes", "60000", "--threads", "1"]


def test_whole_step_rows_of_different_scenes_or_levels_do_not_share_a_key():
    from sphstudy.bench_against import _key

    base = {"kernel": "quintic", "scheme": "modern_shift_mean", "N": 30000, "threads": 1}
    keys = {_key(base), _key(base | {"scene": "channel", "levels": 1}), _key(base | {"scene": "channel", "levels": 2}),
            _key(base | {"scene": "stream", "levels": 2}), _key(base | {"precision": "float32"})}
    assert len(keys) == 5
