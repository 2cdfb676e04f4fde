"""zstd-compressed MCAP chunks: the recorder's default, read by analyze and replay like plain bags."""
from __future__ import annotations

import pytest

from bags_helpers import consensus_scenario, write_scenario
from experiment_manager.bags import io as bagio
from experiment_manager.bags.analyze import analyze_bag
from experiment_manager.bags.recorder import DEFAULT_COMPRESSION, BagWriter, make_recorder_factory


def _chunk_compressions(bag):
    from mcap.reader import make_reader

    (mcap_file,) = bag.glob("*.mcap")
    with open(mcap_file, "rb") as fh:
        return {c.compression for c in make_reader(fh).get_summary().chunk_indexes}


def _messages(bag):
    with bagio.open_reader(bag) as reader:
        return [(c.topic, stamp, bytes(raw)) for c, stamp, raw in reader.messages()]


def test_compressed_bag_has_zstd_chunks_and_the_same_messages_and_analysis(tmp_path):
    sc = consensus_scenario(robots=6, approach="poa")
    plain = write_scenario(tmp_path / "plain", sc)
    packed = write_scenario(tmp_path / "packed", sc, compression="zstd")
    assert _chunk_compressions(plain) == {""}
    assert _chunk_compressions(packed) == {"zstd"}
    assert _messages(packed) == _messages(plain)  # bit for bit, in the same order
    a, b = analyze_bag(plain), analyze_bag(packed)
    assert b.row == a.row and b.trajectory == a.trajectory and b.chains == a.chains
    assert b.warnings == [] and b.bag_bytes < a.bag_bytes  # smaller, nothing lost
    assert bagio.bag_size_per_sim_minute(packed) < bagio.bag_size_per_sim_minute(plain)


def test_replay_reads_a_compressed_bag(tmp_path):
    import rclpy

    from experiment_manager.bags.replay import replay

    sc = consensus_scenario(robots=4)
    plain = write_scenario(tmp_path / "plain", sc)
    packed = write_scenario(tmp_path / "packed", sc, compression="zstd")
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=68)
    try:
        a = replay(plain, rate=1000.0, context=context)
        b = replay(packed, rate=1000.0, context=context)
    finally:
        rclpy.try_shutdown(context=context)
    assert b.published == a.published > 0 and b.per_topic == a.per_topic
    assert b.sim_span_s == a.sim_span_s


def test_unknown_compression_is_refused_and_sqlite_is_never_compressed(tmp_path, monkeypatch):
    with pytest.raises(ValueError, match="compression must be one of none, zstd"):
        BagWriter(tmp_path / "x", compression="lz4")
    assert not (tmp_path / "x").exists()
    w = BagWriter(tmp_path / "s", storage="sqlite3", compression="zstd")
    assert w.compression == "none"
    w.close()
    sc = consensus_scenario(robots=2)
    monkeypatch.delenv("POI_BAG_COMPRESSION", raising=False)
    recorder, _ = make_recorder_factory(sc.run, sc.plan, tmp_path / "r")
    assert recorder.compression == DEFAULT_COMPRESSION == "zstd"
    monkeypatch.setenv("POI_BAG_COMPRESSION", "none")
    assert make_recorder_factory(sc.run, sc.plan, tmp_path / "r")[0].compression == "none"
    monkeypatch.setenv("POI_BAG_COMPRESSION", "gzip")
    with pytest.raises(ValueError, match="got 'gzip'"):
        make_recorder_factory(sc.run, sc.plan, tmp_path / "r")
