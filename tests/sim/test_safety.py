from __future__ import annotations

import dataclasses

from sim.kinematics import Reference
from sim.predicates import Thresholds
from sim.robot import RobotParams
from sim.safety import SafetyMonitor

P = RobotParams()
TH = Thresholds()


def test_standing_is_safe() -> None:
    mon = SafetyMonitor(TH)
    m = Reference.neutral(P).measurement()
    for k in range(20):
        assert not mon.update(dataclasses.replace(m, time=k * 0.01))
    assert mon.report().min_support_margin > 0.1


def test_tilt_and_body_contact_are_falls() -> None:
    m = Reference.neutral(P).measurement()
    mon = SafetyMonitor(TH)
    assert mon.update(dataclasses.replace(m, tilt=TH.tilt_max + 0.01))
    assert "tilt" in (mon.report().reason or "")
    mon.reset()
    assert mon.update(dataclasses.replace(m, body_contact=True))


def test_com_outside_support_needs_to_persist() -> None:
    ref = Reference.neutral(P)
    ref.x = ref.y = 0.05  # COM towards leg 0 ...
    ref.feet[0][2] += 0.02  # ... which is in the air
    ref.invalidate()
    m = ref.measurement()
    mon = SafetyMonitor(TH)
    assert not mon.update(dataclasses.replace(m, time=0.0))  # a blip is not a fall
    other = Reference.neutral(P).measurement()
    assert not mon.update(dataclasses.replace(other, time=0.05))
    t = 0.1
    fell = False
    while t < 0.1 + TH.com_outside_time + 0.05:
        fell = mon.update(dataclasses.replace(m, time=t))
        t += 0.01
    assert fell and "outside" in (mon.report().reason or "")
