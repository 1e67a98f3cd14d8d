"""benchmarks/init_variance.py: VDP's variances of the untrained actor against a Monte
Carlo over weight draws, at a small and at a large initial rho."""

import pytest


def test_vdp_matches_sampling_at_small_rho_and_breaks_down_at_large_rho(benchmark_script):
    script = benchmark_script("init_variance")
    out = script.main(["--steps", "1", "--samples", "64", "--rhos", "-9", "-5"])
    small, large = out["rows"]
    assert out["frames"] == 16 and small["rho_init"] == -9.0
    # at s = 1.2e-4 the first-order rule tracks the sampled logit variance
    assert 0.7 < small["logit_var_median"] / small["mc_logit_var_median"] < 1.5
    assert small["frames_softmax_var_over_quarter"] == 0.0
    # at s = 6.7e-3 it returns softmax variances no probability can have; sampling cannot
    assert large["frames_softmax_var_over_quarter"] == 1.0
    assert large["mc_softmax_var_median"] <= 0.25 * 64 / 63 < large["softmax_var_median"]
    assert large["logit_var_median"] > 100 * small["logit_var_median"]


@pytest.mark.parametrize("option", [["--steps", "0"], ["--samples", "1"], ["--samples", "x"]])
def test_a_bad_size_exits_2_before_any_work(benchmark_script, option, capsys):
    with pytest.raises(SystemExit) as stop:
        benchmark_script("init_variance").main(option)
    assert stop.value.code == 2 and option[0] in capsys.readouterr().err


def test_the_rho_grid_spans_the_searchs_range(benchmark_script):
    """RHOS covers the built-in search's initial-rho range, end to end."""
    from activeslam.apps.tuning import load_tune_spec

    lo, hi = load_tune_spec("objectives").space["network.rho_init"]["uniform"]
    rhos = benchmark_script("init_variance").RHOS
    assert (min(rhos), max(rhos)) == (lo, hi) and -6.9 in rhos  # and the thesis code's
