"""The latency bookkeeping of the benchmark peer (tests/python/axode_peer.py): an input
the node coalesced into a later update counts with the time until that later reply."""
import os
import sys

sys.path.insert(0, os.path.dirname(__file__))

from axode_peer import superseded_latencies  # noqa: E402


def test_answered_inputs_count_with_their_own_reply():
    sent = {(1, 0): 10.000, (1, 1): 10.010, (1, 2): 10.020}
    arrival = {(1, 0): 10.0004, (1, 1): 10.0105, (1, 2): 10.0203}
    lat = superseded_latencies(sent, arrival)
    assert [round(x, 6) for x in lat] == [0.4, 0.5, 0.3]


def test_a_coalesced_input_counts_until_the_next_reply():
    # (1, 1) was taken together with (1, 2): one reply, carrying (1, 2)'s stamp.
    sent = {(1, 0): 1.000, (1, 1): 1.001, (1, 2): 1.002, (1, 3): 1.003}
    arrival = {(1, 0): 1.0004, (1, 2): 1.0025, (1, 3): 1.0034}
    lat = superseded_latencies(sent, arrival)
    assert [round(x, 6) for x in lat] == [0.4, 1.5, 0.5, 0.4]


def test_a_reply_that_came_before_a_later_one_bounds_earlier_inputs():
    # A later input's reply that arrived before the earlier input's own reply is the
    # first moment the peer held a state at least as new.
    sent = {(1, 0): 2.000, (1, 1): 2.001}
    arrival = {(1, 0): 2.0030, (1, 1): 2.0015}
    lat = superseded_latencies(sent, arrival)
    assert [round(x, 6) for x in lat] == [1.5, 0.5]


def test_inputs_after_the_last_reply_are_unanswered():
    sent = {(1, 0): 3.000, (1, 1): 3.001, (1, 2): 3.002}
    arrival = {(1, 0): 3.0005}
    assert superseded_latencies(sent, arrival)[1:] == [None, None]
