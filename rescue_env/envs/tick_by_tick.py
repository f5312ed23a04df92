"""Per-tick reference forms of the env's windowed hot path.

The env runs its sensors, detector and alarm once per control step over that
step's sensor ticks (``measure_window`` / ``update_window``). These adapters
give the same objects their per-tick semantics (one ``measure`` / ``update``
per tick), which is what the windows must reproduce: the tests compare the
two and the env benchmark times them side by side.
"""

from __future__ import annotations

import numpy as np

from detector.alarm import AlarmTrace


class TickByTickSensor:
    """A sensor whose ``measure_window`` is a plain loop of ``measure`` calls."""

    def __init__(self, sensor):
        self.sensor = sensor

    def measure_window(self, t_s, *arrays):
        readings = [self.sensor.measure(float(t), *(a[k] for a in arrays)) for k, t in enumerate(t_s)]
        kind = type(readings[0])
        return kind._make(np.stack([np.asarray(r[i]) for r in readings]) for i in range(len(kind._fields)))


class TickByTickDetector:
    """A detector without ``update_window``: the env then calls ``update`` once per tick."""

    def __init__(self, detector):
        self.detector = detector

    def update(self, *twists, valid=None):
        return self.detector.update(*twists, valid=valid)


class TickByTickAlarm:
    """An alarm whose ``update_window`` is a loop of per-tick ``update`` calls."""

    def __init__(self, alarm):
        self.alarm = alarm

    def update_window(self, estimate):
        raised, rising, falling = [], [], []
        for k in range(estimate.p_entrapped.shape[0]):
            raised.append(self.alarm.update(estimate.p_entrapped[k], estimate.p_stationary[k] < 0.5))
            rising.append(self.alarm.rising_edge)
            falling.append(self.alarm.falling_edge)
        return AlarmTrace(np.array(raised), np.array(rising), np.array(falling))


def tick_by_tick(encoders, reference, detector, alarm) -> tuple:
    """The per-tick forms of a window hot path: ``(encoders, reference, detector, alarm)``, wrapped."""
    return (
        TickByTickSensor(encoders),
        TickByTickSensor(reference),
        TickByTickDetector(detector),
        TickByTickAlarm(alarm),
    )
