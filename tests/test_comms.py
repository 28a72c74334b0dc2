"""Comms channels driven directly (docs/model.md, Communication): delay, radio budget, failure, dropout, voice range and limit.

A ``Comms`` is built on a bare ``simpy.Environment`` with fake callables: ``deliver`` records
(receiver, items, time), ``positions`` and ``agents`` return fixed arrays. Every expected
outcome follows from the channel rules, e.g. a message of n items is 4 + 8n bytes.
"""

from __future__ import annotations

import numpy as np
import pytest
import simpy

from rescue_des.comms import Comms, Item, message_size
from rescue_des.events import Message
from rescue_des.scenario import Scenario

DT = 60.0


class Net:
    """Fake world around one ``Comms``: five humans, of whom 0, 1, 2, 3 listen to the radio."""

    def __init__(self, **changes) -> None:
        quiet = {"comms.voice.dropout": 0.0, "comms.radio.dropout": 0.0}
        cfg = Scenario().with_changes(**{**quiet, **changes}).comms
        self.env = simpy.Environment()
        self.xy = np.array([[0.0, 0.0], [10.0, 0.0], [0.0, 30.0], [30.5, 0.0], [21.3, 21.3]])
        self.agent_ids = np.array([0, 1, 2, 3])
        self.got: list[tuple[int, list[Item], float]] = []
        self.events: list[Message] = []
        self.comms = Comms(
            self.env,
            cfg,
            DT,
            np.random.default_rng(0),
            self.events.append,
            lambda receivers, items, t: self.got.extend((r, list(items), t) for r in receivers),
            lambda: self.xy.copy(),
            lambda: self.agent_ids,
        )

    def at(self, t: float) -> None:
        """Advance simulated time to ``t`` (events at exactly ``t`` not yet processed)."""
        if t > self.env.now:
            self.env.run(until=t)

    def status(self) -> list[str]:
        return [m.status for m in self.events]

    def receivers(self) -> set[int]:
        return {r for r, _, _ in self.got}


def items(n: int, first: int = 0) -> list[Item]:
    return [Item("blockade", first + k, 0.0) for k in range(n)]


def test_message_size_is_header_plus_items() -> None:
    assert message_size([]) == 4
    assert message_size(items(12)) == 100


@pytest.mark.parametrize("channel", ["radio", "voice"])
@pytest.mark.parametrize("delay", [1.0, 2.5])
def test_message_arrives_after_its_delay_and_not_before(channel: str, delay: float) -> None:
    net = Net(**{f"comms.{channel}.delay_cycles": delay})
    net.at(10.0)
    sent = items(3)
    assert getattr(net.comms, channel)(0, sent) is True
    arrival = 10.0 + delay * DT  # 70 s or 160 s
    net.at(arrival - 1e-6)
    assert net.got == []
    assert net.events == []  # a delivered message is reported when it arrives, not when sent
    net.at(arrival + 1e-6)
    expected = {1, 2, 3} if channel == "radio" else {1, 2}  # radio: the other agents; voice: within 30 m
    assert net.receivers() == expected
    assert all(t == arrival and got == sent for _, got, t in net.got)
    (msg,) = net.events
    assert (msg.status, msg.channel, msg.sender, msg.sent, msg.time) == ("delivered", channel, 0, 10.0, arrival)
    assert msg.cycle == int(arrival // DT)
    assert (msg.receivers, msg.lost, msg.size) == (len(expected), 0, 4 + 8 * 3)


def test_radio_budget_refuses_past_the_budget_and_renews_next_cycle() -> None:
    net = Net(**{"comms.radio.budget_bytes": 100})
    c = net.comms
    net.at(5.0)
    assert c.radio(0, items(5)) is True  # 44 B, used 44
    assert c.radio(1, items(5)) is True  # 44 B, used 88
    assert c.radio(2, items(5)) is False  # 132 > 100
    assert c.radio(3, items(1)) is True  # 12 B: used exactly 100, the budget itself is allowed
    assert c.radio(0, items(0)) is False  # even a bare header is past it now
    assert net.status() == ["over_budget", "over_budget"]
    assert all(m.time == 5.0 and m.receivers == 0 for m in net.events)
    net.at(59.0)  # still cycle 0
    assert c.radio(2, items(5)) is False
    net.at(60.0)  # cycle 1: a fresh budget
    assert c.radio(2, items(12)) is True  # 100 B
    assert c.radio(0, items(1)) is False
    net.at(200.0)
    delivered = [m for m in net.events if m.status == "delivered"]
    assert sorted((m.sender, m.sent) for m in delivered) == [(0, 5.0), (1, 5.0), (2, 60.0), (3, 5.0)]
    assert [m.status for m in net.events].count("over_budget") == 4
    assert c.delivered == 4


def test_radio_failure_one_fails_every_message() -> None:
    net = Net(**{"comms.radio.failure": 1.0})
    for k in range(6):
        net.at(k * 45.0)
        assert net.comms.radio(k % 4, items(2)) is False
    net.at(600.0)
    assert net.status() == ["failed"] * 6
    assert net.got == [] and net.comms.delivered == 0


def test_radio_dropout_one_reaches_no_one_zero_reaches_everyone() -> None:
    lost_all = Net(**{"comms.radio.dropout": 1.0})
    assert lost_all.comms.radio(1, items(2)) is True  # accepted at send; lost on arrival
    lost_all.at(100.0)
    (msg,) = lost_all.events
    assert (msg.status, msg.receivers, msg.lost) == ("delivered", 0, 3)
    assert lost_all.got == []

    heard_all = Net(**{"comms.radio.dropout": 0.0})
    heard_all.comms.radio(1, items(2))
    heard_all.at(100.0)
    (msg,) = heard_all.events
    assert (msg.receivers, msg.lost) == (3, 0)
    assert sorted(r for r, _, _ in heard_all.got) == [0, 2, 3]  # every agent but the sender, once each


def test_voice_dropout_one_reaches_no_one() -> None:
    net = Net(**{"comms.voice.dropout": 1.0})
    assert net.comms.voice(0, items(1)) is True
    net.at(100.0)
    (msg,) = net.events
    assert (msg.receivers, msg.lost) == (0, 2) and net.got == []


def test_voice_is_heard_by_humans_within_range_at_the_time_of_sending() -> None:
    net = Net()
    net.agent_ids = np.array([0, 3])  # voice does not care who has a radio
    assert net.comms.voice(0, items(1)) is True
    net.xy[1] = [500.0, 0.0]  # walks off after it was said: it still hears it
    net.at(100.0)
    # 1 at 10 m, 2 at exactly 30 m hear; 3 at 30.5 m and 4 at 30.12 m do not
    assert net.receivers() == {1, 2}
    assert net.events[0].receivers == 2


def test_voice_with_no_one_in_range_is_refused() -> None:
    net = Net()
    net.xy[1:] = [[0.0, 31.0], [31.0, 0.0], [-40.0, 0.0], [100.0, 100.0]]
    assert net.comms.voice(0, items(1)) is False
    assert net.status() == ["no_receiver"]


def test_voice_limit_one_message_per_agent_per_cycle() -> None:
    net = Net()
    c = net.comms
    net.at(61.0)
    assert c.voice(0, items(1)) is True
    assert c.voice(0, items(1)) is False  # the second of agent 0 in cycle 1
    assert c.voice(1, items(1)) is True  # the limit is per agent
    net.at(119.0)
    assert c.voice(0, items(1)) is False  # still cycle 1
    net.at(120.0)
    assert c.voice(0, items(1)) is True  # cycle 2
    refused = [m for m in net.events if m.status == "over_budget"]
    assert [(m.sender, m.time) for m in refused] == [(0, 61.0), (0, 119.0)]
    net.at(400.0)
    assert sorted((m.sender, m.sent) for m in net.events if m.status == "delivered") == [
        (0, 61.0),
        (0, 120.0),
        (1, 61.0),
    ]


def test_voice_message_is_cut_to_256_bytes() -> None:
    net = Net()
    net.comms.voice(0, items(40))
    net.at(100.0)
    kept = (256 - 4) // 8  # 31 items
    assert all(got == items(kept) for _, got, _ in net.got)
    assert net.events[0].size == 4 + 8 * kept == 252


@pytest.mark.parametrize("channel", ["radio", "voice"])
def test_channel_down_refuses_and_channel_up_restores(channel: str) -> None:
    net = Net()
    c = net.comms
    other = "voice" if channel == "radio" else "radio"
    c.set_up(channel, False)
    assert getattr(c, channel)(0, items(1)) is False
    assert getattr(c, other)(1, items(1)) is True  # the other channel is unaffected
    net.at(60.0)
    c.set_up(channel, True)
    assert getattr(c, channel)(0, items(1)) is True
    net.at(300.0)
    assert [(m.channel, m.status) for m in net.events if m.status != "delivered"] == [(channel, "channel_down")]
    delivered = sorted((m.channel, m.sender, m.sent) for m in net.events if m.status == "delivered")
    assert delivered == sorted([(other, 1, 0.0), (channel, 0, 60.0)])
