"""The episode/status events, defined once in pcaif_ros.status: the JSON the nodes send (field
names as in bags already recorded), validation with a reason, and reading old bags' events."""

import json

import pytest

from pcaif_ros.status import REQUIRED_FIELDS, StatusError, StatusEvent, StatusMessage


def test_an_event_round_trips_with_the_json_field_names_of_recorded_bags():
    ev = StatusMessage.now("arm_sim", StatusEvent.BEGIN, "r1", episode=2, letter="a", stamp0_ns=5, dt_ns=10)
    d = json.loads(ev.to_json())
    assert list(d) == ["node", "event", "wall_ns", "episode", "letter", "stamp0_ns", "dt_ns", "run_id"]
    assert d["event"] == "begin" and d["run_id"] == "r1" and isinstance(d["wall_ns"], int)
    back = StatusMessage.from_json(ev.to_json())
    assert back == ev and back.event is StatusEvent.BEGIN and back.episode == 2
    # read as the JSON object, as the runner's callers do
    assert back["node"] == "arm_sim" and back.get("event") == "begin" and back["letter"] == "a"
    assert dict(back) == d and back.get("reason") is None


def test_without_run_id_or_wall_clock_they_are_left_out():
    ev = StatusMessage("visual_pcrnn", StatusEvent.PARAMETERS, {"values": {"alpha_h": 0.1}})
    assert json.loads(ev.to_json()) == {"node": "visual_pcrnn", "event": "parameters", "values": {"alpha_h": 0.1}}
    old = StatusMessage.from_json('{"node": "arm_sim", "event": "parameters", "values": {"perturbation": "white"}}')
    assert old.wall_ns is None and old.run_id == "" and old.get("run_id", "mine") == "mine"


@pytest.mark.parametrize("text, reason", [
    ("not json", "not JSON"),
    ("[1, 2]", "not a JSON object"),
    ('{"event": "done", "episode": 0}', "without 'node'"),
    ('{"node": "arm_sim", "episode": 0}', "without 'event'"),
    ('{"node": "arm_sim", "event": "finished"}', "unknown status event 'finished' from arm_sim"),
    ('{"node": "", "event": "done", "episode": 0}', "needs its node's name"),
    ('{"node": "arm_sim", "event": "aborted", "episode": 0}', "aborted event of arm_sim without reason"),
    ('{"node": "arm_sim", "event": "done", "episode": 0, "wall_ns": "x"}', "wall_ns must be an integer"),
])
def test_malformed_events_are_refused_naming_the_problem(text, reason):
    with pytest.raises(StatusError, match=reason):
        StatusMessage.from_json(text)


def test_every_kind_has_its_required_fields_and_malformed_is_what_a_reader_keeps():
    assert set(REQUIRED_FIELDS) == set(StatusEvent)
    bad = StatusMessage.malformed("status message is not JSON")
    assert bad.event is StatusEvent.MALFORMED and bad["reason"] == "status message is not JSON"
    with pytest.raises(StatusError, match="not fields of the event"):
        StatusMessage("arm_sim", StatusEvent.DONE, {"episode": 0, "run_id": "x"})
