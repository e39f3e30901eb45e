"""Reference lubrication controller: application time, lockout, hourly limit, edges."""
import pytest

from squeal_ros.runtime.lubrication import Lubricator, LubricatorConfig
from squeal_ros.validation import ParameterError


def test_application_lasts_apply_duration():
    lub = Lubricator(LubricatorConfig(apply_duration_s=30.0, lockout_s=10.0))
    assert not lub.active(0.0)
    out = lub.apply(5.0)
    assert out.accepted and out.start_s == 5.0
    assert lub.active(34.9) and lub.remaining_s(20.0) == pytest.approx(15.0)
    assert not lub.active(35.0)


def test_busy_lockout_and_hourly_limit():
    lub = Lubricator(LubricatorConfig(apply_duration_s=10.0, lockout_s=20.0, max_per_hour=3))
    assert lub.apply(0.0).accepted
    busy = lub.apply(5.0)
    assert not busy.accepted and busy.reason.startswith('busy')
    locked = lub.apply(25.0)  # ended at 10 s, 15 s < 20 s lockout
    assert not locked.accepted and locked.reason.startswith('lockout')
    assert lub.apply(30.0).accepted
    assert lub.apply(60.0).accepted
    limit = lub.apply(90.0)   # 3 starts within the hour
    assert not limit.accepted and limit.reason.startswith('max_per_hour')
    assert lub.apply(3600.0).accepted  # the start at 0 s has left the 3600 s window
    assert lub.applications == 4 and lub.refusals == 3


def test_request_rising_edge_only():
    lub = Lubricator(LubricatorConfig(apply_duration_s=1.0, lockout_s=0.0))
    assert lub.request(0.0, True).accepted
    assert lub.request(0.5, True) is None      # still True: no new edge
    assert lub.request(2.0, False) is None
    assert lub.request(3.0, True).accepted
    assert lub.applications == 2


def test_bad_config():
    with pytest.raises(ParameterError) as err:
        LubricatorConfig(apply_duration_s=0.0)
    assert err.value.field == 'lubricator.apply_duration_s'
