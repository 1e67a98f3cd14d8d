"""benchmarks/init_variance.py: VDP's variances of the untrained actor against a Monte
Carlo over weight draws, at a small and at a large initial rho."""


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
