"""The comms channel: latency, loss, range, payloads and determinism."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rescue_env.mission.comms import ESTIMATE_KEY, Channel, ChannelConfig, ChannelStats

HERE, NEAR, FAR = np.array([0.0, 0.0]), np.array([10.0, 0.0]), np.array([80.0, 0.0])


def channel(seed: int = 0, **config) -> Channel:
    return Channel(ChannelConfig(**config), np.random.default_rng(seed))


def send(ch: Channel, t: float, sender: str = "rover_0", kind: str = "sos", **kw) -> None:
    ch.send(
        t,
        sender,
        kind,
        kw.pop("payload", {"seq": t}),
        kw.pop("true", HERE),
        kw.pop("estimate", HERE + 0.3),
        **kw,
    )


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("latency_s", -0.1),
        ("latency_s", math.inf),
        ("latency_jitter_s", math.nan),
        ("drop_probability", 1.0),
        ("drop_probability", -0.01),
        ("range_m", 0.0),
        ("range_m", math.nan),
        ("range_m", True),
        ("blackouts_s", ((5.0, 2.0),)),
        ("blackouts_s", ((-1.0, 2.0),)),
        ("blackouts_s", ((1.0, math.inf),)),
        ("blackouts_s", ((1.0,),)),
    ],
)
def test_bad_config_is_rejected_naming_the_field(field, value):
    with pytest.raises(ValueError, match=field):
        ChannelConfig(**{field: value})


def test_unlimited_range_is_allowed():
    ch = channel(range_m=math.inf, drop_probability=0.0, latency_s=0.0)
    send(ch, 0.0)
    assert len(ch.deliver(0.0, {"rover_0": HERE, "rover_1": np.array([1e9, 0.0])})) == 1


def test_latency_is_honoured():
    ch = channel(latency_s=0.3, drop_probability=0.0)
    positions = {"rover_0": HERE, "rover_1": NEAR}
    send(ch, 1.0)
    assert ch.deliver(1.0, positions) == []
    assert ch.deliver(1.29, positions) == []
    assert ch.in_flight == 1
    (msg,) = ch.deliver(0.1 + 0.2 + 1.0, positions)  # 1.3000000000000003: a float hair late is on time
    assert (msg.sender, msg.recipient, msg.kind) == ("rover_0", "rover_1", "sos")
    assert msg.sent_t_s == 1.0 and msg.arrival_t_s == pytest.approx(1.3)
    assert ch.deliver(5.0, positions) == [] and ch.in_flight == 0


def test_a_late_deliver_call_returns_everything_due_in_arrival_order():
    ch = channel(latency_s=0.2, latency_jitter_s=0.5, drop_probability=0.0, seed=3)
    for k in range(50):
        send(ch, 0.01 * k, payload={"seq": k})
    messages = ch.deliver(10.0, {"rover_0": HERE, "rover_1": NEAR})
    arrivals = [m.arrival_t_s for m in messages]
    assert len(messages) == 50 and arrivals == sorted(arrivals)
    for m in messages:
        assert 0.2 <= m.arrival_t_s - m.sent_t_s < 0.7
    order = [m.payload["seq"] for m in messages]
    assert order != sorted(order)  # jitter reorders


def test_messages_are_dropped_at_the_configured_rate():
    ch = channel(latency_s=0.0, drop_probability=0.2, seed=1)
    n = 5000
    delivered = 0
    for k in range(n):
        send(ch, float(k))
        delivered += len(ch.deliver(float(k), {"rover_0": HERE, "rover_1": NEAR}))
    # Binomial: std sqrt(0.16 / 5000) = 0.0057; 0.02 is 3.5 sigma.
    assert delivered / n == pytest.approx(0.8, abs=0.02)
    assert ch.stats == ChannelStats(sent=n, delivered=delivered, dropped=n - delivered)


def test_broadcasts_reach_every_other_agent_and_unicasts_only_their_recipient():
    ch = channel(latency_s=0.0, drop_probability=0.0)
    positions = {"rover_2": NEAR, "rover_0": HERE, "rover_1": NEAR + 1}
    send(ch, 0.0, sender="rover_1")
    assert [m.recipient for m in ch.deliver(0.0, positions)] == ["rover_0", "rover_2"]
    send(ch, 0.0, sender="rover_1", recipient="rover_2", kind="position")
    assert [(m.recipient, m.kind) for m in ch.deliver(0.0, positions)] == [("rover_2", "position")]
    send(ch, 0.0, sender="rover_1", recipient="rover_9")
    assert ch.deliver(0.0, positions) == []
    assert ch.stats.undeliverable == 1


def test_out_of_range_messages_are_not_delivered():
    ch = channel(latency_s=0.0, drop_probability=0.0, range_m=50.0)
    send(ch, 0.0)
    assert ch.deliver(0.0, {"rover_0": HERE, "rover_1": FAR}) == []
    send(ch, 1.0)
    assert len(ch.deliver(1.0, {"rover_0": HERE, "rover_1": np.array([30.0, 40.0])})) == 1  # exactly 50 m
    assert ch.stats.out_of_range == 1 and ch.stats.delivered == 1


def test_range_uses_the_senders_position_at_sending_and_the_recipients_at_arrival():
    ch = channel(latency_s=1.0, drop_probability=0.0, range_m=50.0)
    send(ch, 0.0, true=HERE)
    # During the second in flight the recipient came into range and the sender drove off.
    (msg,) = ch.deliver(1.0, {"rover_0": FAR + 100, "rover_1": np.array([40.0, 0.0])})
    assert msg.recipient == "rover_1"
    send(ch, 2.0, true=HERE)
    assert ch.deliver(3.0, {"rover_0": HERE, "rover_1": FAR}) == []


def test_range_is_horizontal_and_accepts_3d_positions():
    ch = channel(latency_s=0.0, drop_probability=0.0, range_m=50.0)
    send(ch, 0.0, true=np.array([0.0, 0.0, 0.0]))
    assert len(ch.deliver(0.0, {"rover_0": HERE, "rover_1": np.array([49.0, 0.0, 30.0])})) == 1


def test_messages_carry_the_estimated_position_not_the_true_one():
    ch = channel(latency_s=0.0, drop_probability=0.0)
    payload = {"pose": np.array([1.0, 2.0, 0.5]), "note": ["x"]}
    estimate = np.array([1.2, 1.9])
    ch.send(0.0, "rover_0", "sos", payload, np.array([1.0, 2.0]), estimate)
    payload["pose"][0] = 99.0  # the sender keeps using its objects
    payload["note"].append("y")
    estimate[0] = 99.0
    (msg,) = ch.deliver(0.0, {"rover_0": HERE, "rover_1": NEAR})
    np.testing.assert_array_equal(msg.sender_position_estimate_m, [1.2, 1.9])
    np.testing.assert_array_equal(msg.payload[ESTIMATE_KEY], [1.2, 1.9])
    np.testing.assert_array_equal(msg.payload["pose"], [1.0, 2.0, 0.5])
    assert msg.payload["note"] == ["x"]
    with pytest.raises(TypeError):
        msg.payload["pose"] = None
    with pytest.raises(ValueError):
        msg.payload["pose"][0] = 0.0


def run_traffic(ch: Channel) -> list[tuple]:
    out = []
    for k in range(400):
        t = 0.05 * k
        send(ch, t, sender=f"rover_{k % 3}", payload={"k": k})
        moving = np.array([60.0 * math.sin(0.1 * k), 0.0])
        for m in ch.deliver(t, {"rover_0": HERE, "rover_1": NEAR, "rover_2": moving}):
            out.append((m.sender, m.recipient, m.kind, m.sent_t_s, m.arrival_t_s, m.payload["k"]))
    return out


def test_same_seed_gives_the_same_deliveries():
    config = dict(latency_s=0.1, latency_jitter_s=0.3, drop_probability=0.3)
    a, b, c = (run_traffic(channel(seed=s, **config)) for s in (7, 7, 8))
    assert a == b and a != c
    assert 0 < len(a) < 800


def test_a_blackout_loses_what_is_sent_inside_it_and_changes_nothing_outside():
    config = dict(latency_s=0.1, latency_jitter_s=0.3, drop_probability=0.3)
    window = (5.0, 15.0)  # sends at t = 0.05 k for k < 400: 0-20 s
    plain, dark = channel(seed=7, **config), channel(seed=7, blackouts_s=(window,), **config)
    a, b = run_traffic(plain), run_traffic(dark)
    assert b == [m for m in a if not window[0] <= m[3] < window[1]]
    assert dark.stats.blacked_out > 0 and dark.stats.dropped == plain.stats.dropped
    assert not ChannelConfig(blackouts_s=(window,)).blacked_out(15.0)


def test_reset_clears_the_channel_and_a_new_rng_replays():
    config = dict(latency_s=0.1, latency_jitter_s=0.3, drop_probability=0.3)
    ch = channel(seed=7, **config)
    first = run_traffic(ch)
    send(ch, 100.0)
    ch.reset(np.random.default_rng(7))
    assert ch.in_flight == 0 and ch.stats == ChannelStats()
    assert run_traffic(ch) == first


def test_bad_messages_are_rejected_with_the_field_named():
    ch = channel()
    with pytest.raises(ValueError, match="sender_position_true must be finite"):
        send(ch, 0.0, true=np.array([np.nan, 0.0]))
    with pytest.raises(ValueError, match="sender_position_estimate must have shape"):
        send(ch, 0.0, estimate=np.zeros(4))
    with pytest.raises(ValueError, match="kind"):
        send(ch, 0.0, kind="")
    with pytest.raises(ValueError, match="itself"):
        send(ch, 0.0, recipient="rover_0")
    with pytest.raises(ValueError, match=ESTIMATE_KEY):
        send(ch, 0.0, payload={ESTIMATE_KEY: 1})
    with pytest.raises(ValueError, match="payload must be a mapping"):
        send(ch, 0.0, payload=[1, 2])
    send(ch, 1.0)
    with pytest.raises(ValueError, match="t_s must not decrease"):
        send(ch, 0.5)
    with pytest.raises(ValueError, match="true_positions\\['rover_1'\\] must be finite"):
        ch.deliver(2.0, {"rover_0": HERE, "rover_1": np.array([np.inf, 0.0])})
    with pytest.raises(ValueError, match="config"):
        Channel(None, np.random.default_rng(0))
    with pytest.raises(ValueError, match="rng"):
        Channel(ChannelConfig(), 42)


def test_the_payload_copy_is_a_deep_copy_that_keeps_atoms_and_shared_objects():
    ch = channel(latency_s=0.0, drop_probability=0.0)
    shared = [1.0]
    pose = (1.0, 2.0, 0.5)
    payload = {"pose": pose, "a": shared, "b": shared, "nested": (1.0, [2.0]), "n": 3, "s": "x"}
    ch.send(0.0, "rover_0", "sos", payload, np.array([1.0, 2.0]), np.array([1.2, 1.9]))
    shared.append(2.0)
    payload["nested"][1].append(3.0)
    (msg,) = ch.deliver(0.0, {"rover_0": HERE, "rover_1": NEAR})
    assert msg.payload["pose"] is pose  # an immutable value needs no copy
    assert msg.payload["a"] == [1.0] and msg.payload["a"] is msg.payload["b"]  # shared, as deepcopy keeps
    assert msg.payload["nested"] == (1.0, [2.0]) and (msg.payload["n"], msg.payload["s"]) == (3, "x")
