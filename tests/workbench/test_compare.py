"""The Compare tab's latency strip and metrics table, from the API's job, result and the client's clock."""

import pytest

from planlab_workbench._compare import latency_parts, latency_strip, metrics_table

JOB = {"id": "j1", "timings_ms": {"queued": 5.0, "run": 100.0, "cspace": 10.0, "prepare": 20.0, "plan": 55.0,
                                  "verify": 8.0}}
RESULT = {"timings_ms": {"cspace": 10.0, "cspace_build": 300.0, "prepare": 20.0, "plan": 55.0, "verify": 8.0},
          "results": [{"planner": "wrn", "found": True, "verified": True, "metrics": {"time_ms": 30.0}, "verify_ms": 3.0},
                      {"planner": "astar_rr", "found": True, "verified": True, "metrics": {"time_ms": 25.0},
                       "verify_ms": 5.0}]}


def test_latency_parts_follow_the_job_from_queue_to_transfer():
    parts = latency_parts(JOB, RESULT, wall_ms=130.0)
    assert parts == [("queue", 5.0), ("C-space", 10.0), ("wavefront", 20.0), ("wrn", 30.0), ("astar_rr", 25.0),
                     ("verify", 8.0), ("worker other", 7.0), ("transfer", 25.0)]
    # The parts add up to what the client waited.
    assert sum(ms for _, ms in parts) == pytest.approx(130.0)


def test_verification_is_summed_over_the_entries_when_the_result_has_no_total():
    result = {**RESULT, "timings_ms": {"cspace": 10.0, "prepare": 20.0}}
    assert dict(latency_parts(JOB, result, None))["verify"] == 8.0
    assert "transfer" not in dict(latency_parts(JOB, result, None))  # no wall clock, no transfer


def test_the_strip_has_one_bar_per_job_with_a_segment_per_phase():
    strip = latency_strip([(JOB, RESULT, 130.0), ({**JOB, "id": "j2"}, RESULT, 150.0)], {"wrn": (1, 2, 3)})
    assert strip.count('class="planlab-latency"') == 2
    assert strip.count('data-phase="transfer"') == 2 and 'data-ms="45.000"' in strip
    assert "rgb(1, 2, 3)" in strip  # a planner's search in its path colour


def test_a_stale_table_shows_every_swatch_grey():
    table = metrics_table(RESULT["results"], {"wrn": (31, 119, 180), "astar_rr": (255, 127, 14)}, stale=True)
    assert "rgb(31, 119, 180)" not in table and table.count("rgb(170, 170, 170)") == 2
