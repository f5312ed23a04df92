"""The rovers' radio: messages between named agents with latency, loss and limited range.

A :class:`Channel` queues each :meth:`Channel.send` as one transmission and
hands out :class:`Message` objects from :meth:`Channel.deliver` once they are
due. The rules, in order, for each transmission and each recipient:

1. **Latency.** A transmission sent at ``t`` arrives at ``t + latency_s +
   U[0, latency_jitter_s)`` (one draw per transmission), and is handed out by
   the first ``deliver`` call at or after that time. Jitter can reorder
   messages; ``deliver`` returns them in arrival order.
2. **Recipients.** A broadcast (no ``recipient``) goes to every agent named in
   ``deliver``'s ``true_positions`` except the sender; a unicast goes to its
   recipient, and is undeliverable if that agent has no position then.
3. **Loss.** Each (transmission, recipient) pair is dropped with probability
   ``drop_probability`` (one draw per pair, recipients in sorted name order).
4. **Blackouts.** A transmission sent inside one of ``blackouts_s``'s
   ``(start, end)`` windows is lost for every recipient (a radio outage:
   interference, a dead relay). The loss draw of rule 3 is made all the same,
   so a blackout changes nothing outside its windows.
5. **Range.** The link exists if the horizontal (x, y) distance between the
   sender's TRUE position when it sent and the recipient's TRUE position at
   arrival is at most ``range_m``. At the rovers' speeds (0.25 m/s) and
   sub-second latencies the two ends move by centimetres during a
   transmission; using the send-time sender position means a message's fate
   does not depend on where its sender went afterwards.

Every message's payload carries the sender's ESTIMATED position under
``"sender_position_estimate_m"`` (what a real rover could put in a packet);
true positions never travel. All randomness comes from the generator the
channel was given, so a seed fixes every delivery.
"""

from __future__ import annotations

import copy
import heapq
import math
import types
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from detector.validation import checked, non_negative_float, tuple_of, unit_float, validate_fields

__all__ = ["ESTIMATE_KEY", "Channel", "ChannelConfig", "ChannelStats", "Message"]

ESTIMATE_KEY = "sender_position_estimate_m"
"""Payload key of the sender's estimated position (world frame, m)."""

# Times are computed as sums like k * 0.1; treat a hair early as on time.
_TIME_TOLERANCE_S = 1e-9


def _drop_probability(name: str, value: object) -> float:
    """A probability in [0, 1): a channel that drops everything would be no channel."""
    p = unit_float(name, value)
    if p >= 1.0:
        raise ValueError(f"{name} must be in [0, 1), got {value!r}")
    return p


def _range(name: str, value: object) -> float:
    """A positive distance in m, or ``math.inf`` for unlimited range (a bool is not a number)."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ValueError(f"{name} must be a number, got {value!r}")
    if not value > 0:  # NaN fails this too
        raise ValueError(f"{name} must be positive (inf for unlimited), got {value!r}")
    return float(value)


@dataclass(frozen=True)
class ChannelConfig:
    """A rover-to-rover radio link.

    The defaults model a local mesh radio: a fifth of a second end to end,
    one packet in twenty lost, 50 m of line-of-sight range.

    Attributes:
        latency_s: fixed delay from sending to arrival.
        latency_jitter_s: width of the uniform extra delay drawn per transmission.
        drop_probability: chance that one (transmission, recipient) pair is lost, in [0, 1).
        range_m: horizontal link range (``math.inf`` for unlimited).
        blackouts_s: ``(start_s, end_s)`` windows of simulated time in which every transmission
            sent is lost (rule 4 of the module docstring); none by default.
    """

    latency_s: float = checked(0.2, non_negative_float)
    latency_jitter_s: float = checked(0.0, non_negative_float)
    drop_probability: float = checked(0.05, _drop_probability)
    range_m: float = checked(50.0, _range)
    blackouts_s: tuple[tuple[float, float], ...] = checked(
        (), tuple_of(tuple_of(non_negative_float, length=2))
    )

    def __post_init__(self) -> None:
        validate_fields(self)
        for k, (start, end) in enumerate(self.blackouts_s):
            if not (math.isfinite(end) and end > start):
                raise ValueError(
                    f"ChannelConfig.blackouts_s[{k}] must be (start_s, end_s) with a finite end_s > start_s, "
                    f"got {(start, end)!r}"
                )

    def blacked_out(self, t_s: float) -> bool:
        """A transmission sent at ``t_s`` falls in a blackout window."""
        return any(start <= t_s < end for start, end in self.blackouts_s)


@dataclass(frozen=True)
class Message:
    """One delivered message. ``payload`` is read-only and holds the sender's estimated position."""

    sender: str
    recipient: str
    kind: str
    sent_t_s: float
    arrival_t_s: float
    payload: Mapping[str, Any]

    @property
    def sender_position_estimate_m(self) -> np.ndarray:
        return self.payload[ESTIMATE_KEY]

    def __deepcopy__(self, memo: dict) -> Message:
        # Immutable all the way down (frozen fields, read-only payload and arrays): a saved
        # episode can share it.
        return self


@dataclass(frozen=True)
class ChannelStats:
    """Counters since the last reset, per (transmission, recipient) pair except ``sent``."""

    sent: int = 0
    delivered: int = 0
    dropped: int = 0
    out_of_range: int = 0
    undeliverable: int = 0
    blacked_out: int = 0


@dataclass(frozen=True)
class _Transmission:
    sender: str
    recipient: str | None
    kind: str
    sent_t_s: float
    arrival_t_s: float
    payload: Mapping[str, Any]
    sender_position_m: np.ndarray

    def __deepcopy__(self, memo: dict) -> _Transmission:
        return self  # immutable, like Message


def _position(owner: str, name: str, value: Any) -> np.ndarray:
    array = np.array(value, dtype=float)  # a copy: the caller may reuse its buffer
    if array.shape not in ((2,), (3,)):
        raise ValueError(f"{owner}: {name} must have shape (2,) or (3,) (world m), got {array.shape}")
    if not np.isfinite(array).all():
        raise ValueError(f"{owner}: {name} must be finite, got {array.tolist()}")
    array.setflags(write=False)
    return array


def _position_now(owner: str, name: str, value: Any) -> list[float]:
    """:func:`_position`'s checks, for a position only used during the call: its values, no copy kept."""
    array = np.asarray(value, dtype=float)
    if array.shape not in ((2,), (3,)):
        raise ValueError(f"{owner}: {name} must have shape (2,) or (3,) (world m), got {array.shape}")
    values = array.tolist()
    if not all(math.isfinite(v) for v in values):
        raise ValueError(f"{owner}: {name} must be finite, got {values}")
    return values


#: Values a deep copy returns as they are.
_ATOMS = (str, int, float, bool, type(None))


def _deep_copy(value: Any, memo: dict) -> Any:
    """``copy.deepcopy(value, memo)``, without its walk for an atom or a tuple of atoms (itself)."""
    if type(value) in _ATOMS or (type(value) is tuple and all(type(v) in _ATOMS for v in value)):
        return value
    return copy.deepcopy(value, memo)


def _name(owner: str, what: str, value: Any) -> str:
    if not isinstance(value, str) or not value:
        raise ValueError(f"{owner}: {what} must be a non-empty string, got {value!r}")
    return value


def _frozen_payload(owner: str, payload: Mapping[str, Any], estimate: np.ndarray) -> Mapping[str, Any]:
    if not isinstance(payload, Mapping):
        raise ValueError(f"{owner}: payload must be a mapping, got {type(payload).__name__}")
    if ESTIMATE_KEY in payload:
        raise ValueError(f"{owner}: payload must not set {ESTIMATE_KEY!r}; pass sender_position_estimate")
    for key in payload:
        _name(owner, "payload keys", key)
    # A deep copy: later changes to the sender's objects must not change a message in flight. (One
    # memo for all values, as a copy of the whole dict would share it.)
    memo: dict = {}
    content = {key: _deep_copy(value, memo) for key, value in payload.items()}
    for value in content.values():
        if isinstance(value, np.ndarray):
            value.setflags(write=False)
    content[ESTIMATE_KEY] = estimate
    return types.MappingProxyType(content)


class Channel:
    """A shared radio channel between named agents; see the module docstring for the rules."""

    def __init__(self, config: ChannelConfig, rng: np.random.Generator) -> None:
        if not isinstance(config, ChannelConfig):
            raise ValueError(f"Channel: config must be a ChannelConfig, got {config!r}")
        self.config = config
        self.reset(rng)

    def reset(self, rng: np.random.Generator | None = None) -> None:
        """Drop everything in flight and zero the counters; ``rng`` replaces the generator."""
        if rng is not None:
            if not isinstance(rng, np.random.Generator):
                raise ValueError(f"Channel: rng must be a numpy.random.Generator, got {rng!r}")
            self._rng = rng
        self._queue: list[tuple[float, int, _Transmission]] = []
        self._sequence = 0
        self._last_t = -math.inf
        self._stats = {
            "sent": 0,
            "delivered": 0,
            "dropped": 0,
            "out_of_range": 0,
            "undeliverable": 0,
            "blacked_out": 0,
        }

    @property
    def stats(self) -> ChannelStats:
        return ChannelStats(**self._stats)

    @property
    def in_flight(self) -> int:
        """Transmissions sent and not yet due."""
        return len(self._queue)

    def _clock(self, owner: str, t_s: float) -> float:
        t = float(t_s)
        if not math.isfinite(t):
            raise ValueError(f"{owner}: t_s must be finite, got {t_s!r}")
        if t < self._last_t:
            raise ValueError(f"{owner}: t_s must not decrease, got {t!r} after {self._last_t!r}")
        self._last_t = t
        return t

    def send(
        self,
        t_s: float,
        sender: str,
        kind: str,
        payload: Mapping[str, Any],
        sender_position_true: np.ndarray,
        sender_position_estimate: np.ndarray,
        recipient: str | None = None,
    ) -> None:
        """Queue a message from ``sender`` (to everyone, or to ``recipient``).

        Args:
            t_s: simulation time of sending (s); times never decrease across calls.
            sender: the sending agent's name.
            kind: what the message is ("sos", "position", "freed", ...).
            payload: the content (string keys); deep-copied.
            sender_position_true: the sender's true world position (2 or 3 values, m), for the range rule.
            sender_position_estimate: the sender's own estimate of its position, carried in the payload.
            recipient: a single recipient, or None to broadcast.
        """
        owner = "Channel.send"
        t = self._clock(owner, t_s)
        sender = _name(owner, "sender", sender)
        kind = _name(owner, "kind", kind)
        if recipient is not None:
            _name(owner, "recipient", recipient)
            if recipient == sender:
                raise ValueError(f"{owner}: {sender!r} cannot send to itself")
        true_position = _position(owner, "sender_position_true", sender_position_true)
        estimate = _position(owner, "sender_position_estimate", sender_position_estimate)
        content = _frozen_payload(owner, payload, estimate)
        cfg = self.config
        delay = cfg.latency_s
        if cfg.latency_jitter_s > 0:
            delay += cfg.latency_jitter_s * float(self._rng.random())
        arrival = t + delay
        transmission = _Transmission(sender, recipient, kind, t, arrival, content, true_position)
        heapq.heappush(self._queue, (arrival, self._sequence, transmission))
        self._sequence += 1
        self._stats["sent"] += 1

    def deliver(self, t_s: float, true_positions: Mapping[str, np.ndarray]) -> list[Message]:
        """The messages due by ``t_s``, in arrival order.

        Args:
            t_s: simulation time (s), not before the last call.
            true_positions: every reachable agent's TRUE world position now (2 or 3 values, m).
        """
        owner = "Channel.deliver"
        t = self._clock(owner, t_s)
        if not isinstance(true_positions, Mapping):
            raise ValueError(f"{owner}: true_positions must be a mapping of agent name to position")
        positions = {
            _name(owner, "agent names", a): _position_now(owner, f"true_positions[{a!r}]", p)
            for a, p in true_positions.items()
        }
        delivered: list[Message] = []
        queue, stats, rng = self._queue, self._stats, self._rng
        p_drop, range_m = self.config.drop_probability, self.config.range_m
        blacked_out = self.config.blacked_out
        names = sorted(positions)
        while queue and queue[0][0] <= t + _TIME_TOLERANCE_S:
            _, _, tx = heapq.heappop(queue)
            if tx.recipient is None:
                recipients = [a for a in names if a != tx.sender]
            elif tx.recipient in positions:
                recipients = [tx.recipient]
            else:
                stats["undeliverable"] += 1
                continue
            for recipient in recipients:
                # Drawn for every pair, in range or not, so the random stream does not depend on geometry.
                lost = p_drop > 0 and float(rng.random()) < p_drop
                (rx, ry, *_), (sx, sy) = positions[recipient], tx.sender_position_m[:2].tolist()
                if lost:
                    stats["dropped"] += 1
                elif blacked_out(tx.sent_t_s):
                    stats["blacked_out"] += 1
                elif math.hypot(rx - sx, ry - sy) > range_m:
                    stats["out_of_range"] += 1
                else:
                    stats["delivered"] += 1
                    delivered.append(
                        Message(tx.sender, recipient, tx.kind, tx.sent_t_s, tx.arrival_t_s, tx.payload)
                    )
        return delivered
