"""The uncertainty monitor on any named signal, by percentile or target false-alarm rate."""

import math

import numpy as np
import pytest

from activeslam.errors import ConfigError
from activeslam.policy import ActionChoice
from activeslam.robustness import UncertaintyMonitor


def test_false_alarm_is_the_percentile_seen_from_the_other_side():
    rng = np.random.default_rng(0)
    clean = rng.lognormal(0.0, 0.3, 20000)
    by_pct = UncertaintyMonitor(99.0).fit(clean[:10000])
    by_fa = UncertaintyMonitor(false_alarm=0.01).fit(clean[:10000])
    assert by_fa.percentile == pytest.approx(99.0) and by_pct.target_false_alarm == pytest.approx(
        0.01
    )
    assert by_fa.threshold == pytest.approx(by_pct.threshold, rel=1e-12)
    assert by_fa.threshold == pytest.approx(np.quantile(clean[:10000], 0.99), rel=1e-12)
    mon = UncertaintyMonitor(false_alarm=0.05).fit(clean[:10000])
    assert mon.flag_rate(clean[10000:]) == pytest.approx(0.05, abs=0.01)
    assert UncertaintyMonitor().signal == "variance" and UncertaintyMonitor().false_alarm is None


def test_named_signals_and_choices():
    mon = UncertaintyMonitor(signal="mutual_information", false_alarm=0.5)
    mon.fit({"mutual_information": [0.0, 1.0, 2.0], "variance": [9.0, 9.0, 9.0]})
    assert mon.threshold == pytest.approx(1.0)
    choice = ActionChoice(np.zeros(2, np.int64), np.full((2, 3), 1 / 3),
                          signals={"mutual_information": np.array([0.5, 1.5])})  # fmt: skip
    assert mon.flag(choice.signals).tolist() == [False, True]
    assert mon.flag([0.5, 1.5]).tolist() == [False, True]  # plain arrays as before
    got = mon.assess({"mutual_information": [0.0, 0.5]}, {"mutual_information": [2.0, 3.0]})
    assert got["auroc"] == 1.0 and got["detection_rate"] == 1.0 and got["false_alarm_rate"] == 0.0
    with pytest.raises(ConfigError, match="'mutual_information' not recorded.*variance"):
        mon.flag({"variance": [1.0]})
    assert math.isnan(mon.flag_rate([]))


def test_bad_settings_are_config_errors():
    for kw in ({"false_alarm": 0.0}, {"false_alarm": 1.0}, {"percentile": 100.0}, {"signal": ""}):
        with pytest.raises(ConfigError):
            UncertaintyMonitor(**kw)
    with pytest.raises(ConfigError, match="before fit"):
        UncertaintyMonitor().flag([1.0])
    with pytest.raises(ConfigError, match="no clean entropy"):
        UncertaintyMonitor(signal="entropy").fit([math.nan])
    assert UncertaintyMonitor(threshold=0.3).flag([0.2, 0.4]).tolist() == [False, True]


def test_low_tail_monitor_calibrates_and_detects_a_falling_signal():
    """Blur lowers sigma_hat: a low-tail monitor alarms below the clean frames' 5 % quantile."""
    rng = np.random.default_rng(0)
    clean, heldout, shifted = (
        rng.normal(size=20000),
        rng.normal(size=20000),
        rng.normal(-2.5, 1, 5000),
    )
    mon = UncertaintyMonitor(signal="sigma_hat", false_alarm=0.05, tail="low").fit(clean)
    assert mon.threshold == pytest.approx(np.percentile(clean, 5.0))
    out = mon.assess(heldout, shifted)
    assert out["false_alarm_rate"] == pytest.approx(0.05, abs=0.006)
    assert out["detection_rate"] > 0.7
    high = UncertaintyMonitor(false_alarm=0.05).fit(clean).assess(heldout, shifted)
    assert out["auroc"] == pytest.approx(1.0 - high["auroc"], abs=1e-12)
    with pytest.raises(ConfigError, match="tail"):
        UncertaintyMonitor(tail="both")
