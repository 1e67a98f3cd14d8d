"""The goals and adaptive-attack tables of the detection study, on hand-made rows."""

from activeslam.apps.detection.goals import adaptive_markdown, goals_markdown


def _row(method, signal, shift, level, auroc, lo, direction="high"):
    return {"method": method, "signal": signal, "shift": shift, "level": level,
            "direction": direction, "auroc": auroc, "auroc_lo": lo, "auroc_hi": auroc + 0.02}  # fmt: skip


def test_goal_takes_the_family_best_and_checks_its_lower_bound():
    rows = [
        _row("bayes-vdp", "variance", "fgsm", "0.05", 0.60, 0.55),
        _row("bayes-vdp", "logit_variance", "fgsm", "0.05", 0.88, 0.86),
        _row("bayes-vdp", "sigma_hat", "fgsm", "0.05", 0.70, 0.65),
        _row("bayes-vdp", "logit_variance", "fgsm", "0.05", 0.99, 0.98, direction="reversed"),
        _row("det-softmax", "entropy", "fgsm", "0.05", 0.50, 0.40),
    ]
    md = goals_markdown(rows)
    vdp = next(line for line in md.splitlines() if "VDP" in line)
    assert "logit_variance" in vdp and "0.88 [0.86" in vdp and "0.70 [0.65" in vdp
    assert vdp.endswith("| yes |")  # 0.86 >= 0.9 - 0.05
    det = next(line for line in md.splitlines() if "softmax" in line)
    assert det.endswith("| no |")


def test_gaussian_goal_is_to_match_sigma_hat():
    rows = [_row("mc-dropout-30", "mutual_information", "gaussian", "0.1", 0.7, 0.6),
            _row("mc-dropout-30", "sigma_hat", "gaussian", "0.1", 1.0, 1.0)]  # fmt: skip
    line = next(x for x in goals_markdown(rows).splitlines() if "MC dropout" in x)
    assert line.endswith("| no |")


def test_adaptive_table_compares_stealth_with_pgd_at_equal_eps():
    rows = [_row("bayes-vdp", "variance", "pgd", "0.1", 0.80, 0.7),
            _row("bayes-vdp", "variance", "stealth_variance", "0.1", 0.55, 0.5),
            _row("bayes-vdp", "entropy", "stealth_variance", "0.1", 0.9, 0.8)]  # fmt: skip
    md = adaptive_markdown(rows)
    assert "| bayes-vdp | variance | 0.1 | 0.80" in md and "-0.25" in md
    assert "entropy" not in md
    assert goals_markdown([]) == "" and adaptive_markdown([]) == ""


def test_world_labels_of_novel_places():
    from activeslam.apps.detection.tables import world_label

    assert world_label("house") == "house"
    assert world_label("procedural:100000") == "procedural:100000"
    assert world_label("/data/maps/turtlebot3_world/map.yaml") == "turtlebot3_world"
    assert world_label("worlds/turtlebot3_dqn_stage4.world") == "turtlebot3_dqn_stage4"
