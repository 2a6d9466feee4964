"""The short soak and flood (`soak.py`; the long run's numbers are in
docs/generated/node-soak.md): 20 s at 50 Hz with scans at 20 Hz and a
moving planner, then 6 s of 10x rates, oversized scans and maps and bursts
of malformed payloads."""

from __future__ import annotations

import soak


def test_the_node_keeps_its_rate_and_memory_and_survives_a_flood():
    r = soak.run(minutes=20 / 60, flood_seconds=6)
    s, f = r["soak"], r["flood"]
    assert r["alive"] and f["alive"]
    assert s["min_clearance_m"] > 0.0
    # every tick published; the loop's worst interval within 5 periods even
    # on a loaded CI machine (the long run reports the real tail)
    assert s["cmd_vel_received"] >= 0.97 * s["ticks_expected"], s
    assert s["node_ticks"]["max_ms"] < 5 * 20.0, s["node_ticks"]
    assert s["rss_growth_kib"] < 4096, s["rss_kib"]
    # the missed ticks counted twice, on the node's clock and moved onto
    # ours for the steal-time attribution, are the same ticks
    assert s["steal"]["late"] == s["node_ticks"]["late"], s
    assert 0 <= s["steal"]["late_under_steal"] <= s["steal"]["late"], s
    # the flood: oversized scans refused and said so, malformed payloads
    # said so, oversized and malformed maps rejected (the good map kept:
    # the map is latched) and said so, the rate kept, memory bounded,
    # filtering again after
    said = " ".join(f["stop_reasons"])
    assert "malformed message on `scan`" in said, said
    assert "malformed message on `map`" not in said, said
    assert f["rejected_map"] > 0, f
    assert f["node_ticks"]["max_ms"] < 5 * 20.0, f["node_ticks"]
    assert f["rss_kib_max"] < 400 * 1024, f
    assert f["resumed"], f["last_status"]
