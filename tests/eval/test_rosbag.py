"""semsearch record / replay: a simulated search as a rosbag2 with the standard topics, read
back by rosbags' own reader, and replayed open loop through a fresh agent."""

from __future__ import annotations

import json

import numpy as np
import pytest

from semsearch import ros
from semsearch.eval.benchmark import start_pose
from semsearch.eval.rosbag import DEFAULT_TOPICS, read_bag_topics, record_episode, replay_bag, write_replay
from semsearch.sim import generate_house

rosbags = pytest.importorskip("rosbags")

EXPECTED_TYPES = {
    "/map": "nav_msgs/msg/OccupancyGrid",
    "/pose": "geometry_msgs/msg/PoseWithCovarianceStamped",
    "/detections": "vision_msgs/msg/Detection3DArray",
    "/cmd_vel": "geometry_msgs/msg/Twist",
    "/plan": "nav_msgs/msg/Path",
    "/search_status": "std_msgs/msg/String",
    "/tf": "tf2_msgs/msg/TFMessage",
}


def _world():
    return generate_house(1, n_rooms=2, ensure=("Television",))


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """One full search (a map every step), the bag and what the agent did at record time."""
    world = _world()
    start = start_pose(world, "rosbag-test", 0, "Television")
    bag = tmp_path_factory.mktemp("rec") / "bag"
    steps = []

    def keep(obs, cmd, agent, info):
        steps.append((obs.time, cmd.v, cmd.omega, cmd.status, obs.grid.data.copy() if not steps else None,
                      obs.pose_mean.copy(), obs.pose_cov.copy()))

    result = record_episode(world, start, "Television", bag, seed=1, time_budget=300.0, map_every=0.0,
                            on_step=keep)
    return bag, result, steps


def test_the_bag_has_the_standard_topics_readable_by_rosbags(recorded):
    bag, result, steps = recorded
    assert result.success  # the house and seed were picked so that the search ends DONE
    topics = read_bag_topics(bag)
    assert {t: ty for t, (ty, _) in topics.items()} == EXPECTED_TYPES
    n = len(steps)
    for t in ("/map", "/pose", "/detections", "/cmd_vel", "/tf"):
        assert topics[t][1] == n, t
    assert 1 <= topics["/plan"][1] <= n and 2 <= topics["/search_status"][1] <= n
    assert (bag / "metadata.yaml").is_file() and list(bag.glob("*.mcap"))
    # Read with rosbags' reader and the Humble definitions, independently of replay_bag.
    from rosbags.rosbag2 import Reader

    store = ros.humble_typestore()
    with Reader(bag) as reader:
        conns = {c.topic: c for c in reader.connections}
        first = {}
        last_status = None
        for conn, stamp, raw in reader.messages(connections=[conns["/map"], conns["/pose"], conns["/search_status"]]):
            msg = store.deserialize_cdr(raw, conn.msgtype)
            if conn.topic == "/search_status":
                last_status = json.loads(msg.data)
            elif conn.topic not in first:
                first[conn.topic] = (stamp, msg)
    assert first["/map"][0] == 0 and first["/pose"][0] == 0  # stamps are simulated time from 0
    np.testing.assert_array_equal(ros.grid_from_ros(first["/map"][1]).data, steps[0][4])
    mean, cov = ros.pose_from_ros(first["/pose"][1])
    np.testing.assert_allclose(mean, steps[0][5], atol=1e-12)
    np.testing.assert_allclose(cov, steps[0][6], atol=1e-15)
    assert last_status["status"] == "DONE"
    assert last_status["declared"]["object_id"] == result.declared["object_id"]


def test_replay_repeats_the_recorded_search(recorded):
    """Same seed, same inputs (a map every step): the same decisions, up to the rounding of
    the polar <-> Cartesian detour of the detections."""
    bag, result, steps = recorded
    rep = replay_bag(bag, "Television", seed=1)
    s = rep.summary
    assert s["steps"] == len(steps) and s["final_status"] == "DONE"
    assert [c[3] for c in rep.commands] == [st[3] for st in steps]
    np.testing.assert_allclose([c[1:3] for c in rep.commands], [st[1:3] for st in steps], atol=1e-4)
    np.testing.assert_allclose([c[0] for c in rep.commands], [st[0] for st in steps], atol=1e-9)
    assert s["declared"]["class_name"] == "Television"
    assert s["declared"]["object_id"] == result.declared["object_id"]
    np.testing.assert_allclose(s["declared"]["mean"], result.declared["mean"], atol=1e-6)
    assert s["recorded_status"]["status"] == "DONE"
    assert s["classes"] == sorted({o.cls for o in _world().objects} | {"Television"})
    assert s["status"][0]["status"] == "EXPLORE" and s["status"][-1]["status"] == "DONE"


def test_record_sqlite3_renamed_topics_and_replay_writes_its_outputs(tmp_path):
    world = _world()
    start = start_pose(world, "rosbag-test", 0, "Television")
    bag = tmp_path / "bag"
    record_episode(world, start, "Television", bag, seed=0, time_budget=6.0, map_every=1.0,
                   storage="sqlite3", topics={"pose": "/amcl_pose"})
    topics = read_bag_topics(bag)
    assert "/amcl_pose" in topics and "/pose" not in topics and list(bag.glob("*.db3"))
    assert topics["/map"][1] == 7  # t = 0, 1, ..., 5 and the last step
    with pytest.raises(ValueError, match="no topic /pose.*/amcl_pose"):
        replay_bag(bag, "Television")
    rep = replay_bag(bag, "Television", topics={"pose": "/amcl_pose"}, frame_every=1.0)
    assert rep.summary["steps"] == topics["/detections"][1] and rep.frames
    written = write_replay(rep, tmp_path / "out", title="t")
    assert [p.name for p in written] == ["summary.json", "commands.csv", "replay.gif"]
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["topics"]["pose"] == "/amcl_pose" and summary["declared"] is None
    lines = (tmp_path / "out" / "commands.csv").read_text().splitlines()
    assert lines[0] == "time,v,omega,status" and len(lines) == 1 + rep.summary["steps"]
    from PIL import Image

    with Image.open(tmp_path / "out" / "replay.gif") as im:
        assert im.format == "GIF" and im.n_frames >= 2


def test_bad_input_is_refused(tmp_path, recorded):
    bag, _, _ = recorded
    with pytest.raises(FileExistsError, match="never overwritten"):
        record_episode(_world(), [1.0, 1.0, 0.0], "Television", bag)
    with pytest.raises(ValueError, match="storage must be one of"):
        record_episode(_world(), [1.0, 1.0, 0.0], "Television", tmp_path / "x", storage="rosbag1")
    with pytest.raises(ValueError, match="topics key must be one of"):
        replay_bag(bag, "Television", topics={"odom": "/odom"})
    with pytest.raises(FileNotFoundError):
        replay_bag(tmp_path / "missing", "Television")
    (tmp_path / "junk.mcap").write_bytes(b"not a bag")
    with pytest.raises(OSError):
        replay_bag(tmp_path / "junk.mcap", "Television")
    assert set(DEFAULT_TOPICS) == {"map", "pose", "detections", "cmd_vel", "plan", "status", "tf"}


def test_cli_record_and_replay(tmp_path, capsys):
    from semsearch.cli import main

    bag = tmp_path / "bag"
    assert main(["record", "--world", "procedural", "--target", "Television", "--seed", "2", "--out", str(bag),
                 "--time-budget", "3"]) == 0
    assert "/detections" in read_bag_topics(bag)
    assert main(["replay", str(bag), "--target", "Television", "--out", str(tmp_path / "r")]) == 0
    summary = json.loads((tmp_path / "r" / "summary.json").read_text())
    assert summary["steps"] == read_bag_topics(bag)["/detections"][1]
    assert "agent steps" in capsys.readouterr().out
    with pytest.raises(SystemExit, match="semsearch replay: .*no topic /odom_pose"):
        main(["replay", str(bag), "--target", "Television", "--pose-topic", "/odom_pose", "--out", str(tmp_path)])


def test_a_users_bag_with_detector_names_and_other_topics(recorded, tmp_path):
    """What `ros2 bag record /map /amcl_pose /detections` gives on a robot whose detector
    says 'tv' and 'couch': the names resolve through the prior, the search is the same."""
    from rosbags.rosbag2 import Reader, Writer

    bag, result, _ = recorded
    store = ros.humble_typestore()
    rename = {"Television": "tv", "Sofa": "couch"}
    user = tmp_path / "user_bag"
    topics = {"/map": "/map", "/pose": "/amcl_pose", "/detections": "/detections"}
    with Reader(bag) as reader, Writer(user, version=9) as writer:
        conns = [c for c in reader.connections if c.topic in topics]
        out = {c.topic: writer.add_connection(topics[c.topic], c.msgtype, typestore=store) for c in conns}
        for conn, stamp, raw in reader.messages(connections=conns):
            if conn.topic == "/detections":
                msg = store.deserialize_cdr(raw, conn.msgtype)
                for det in msg.detections:
                    for hyp in det.results:
                        hyp.hypothesis.class_id = rename.get(hyp.hypothesis.class_id, hyp.hypothesis.class_id)
                raw = store.serialize_cdr(msg, conn.msgtype)
            writer.write(out[conn.topic], stamp, raw)
    rep = replay_bag(user, "tv", seed=1, topics={"pose": "/amcl_pose"})
    s = rep.summary
    assert "Television" in s["classes"] and "Sofa" in s["classes"] and "tv" not in s["classes"]
    assert s["target"] == "Television" and s["final_status"] == "DONE" and s["recorded_status"] is None
    assert s["declared"]["class_name"] == "Television"
    np.testing.assert_allclose(s["declared"]["mean"], result.declared["mean"], atol=1e-6)
