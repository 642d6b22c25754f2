"""``from_path``: the generic result of any family's path (segments, reconfigurations, length, times)."""

from __future__ import annotations

import pytest

from planlab.core.result import PlanResult, from_path


def test_segments_and_reconfigurations_of_a_continuous_path():
    path = [[0, 0], [1, 0], [2, 0], [3, 1], [4, 2], [4, 2.5]]  # east twice, north-east twice, north once
    result = from_path("p", path, time_ms=1.5)
    assert [(s.direction, s.moves) for s in result.segments] == [("0°", 2), ("45°", 2), ("90°", 1)]
    assert result.metrics.reconfigurations == 2 and result.metrics.moves == 5
    assert result.metrics.length == pytest.approx(2 + 2 * 2**0.5 + 0.5)
    assert result.path[0] == [0.0, 0.0, 0.0] and result.segments[-1].end == [4.0, 2.5, 0.0]
    assert result.found and result.metrics.time_ms == 1.5


def test_turns_on_the_spot_repeated_points_and_one_straight_line():
    result = from_path("p", [[0, 0, 0], [0, 0, 90], [0, 0, 90], [0, 0, 350], [1, 0, 350]], time_ms=0)
    assert [(s.direction, s.moves) for s in result.segments] == [("rotate", 2), ("0°", 1)]
    assert result.metrics.rotation_deg == pytest.approx(90 + 100) and result.metrics.moves == 3
    assert from_path("p", [[0, 0], [5, 5], [10, 10]], time_ms=0).metrics.reconfigurations == 0
    assert from_path("p", [[0, 0]], time_ms=0).segments == []


def test_times_and_family_metrics_travel_with_the_result_and_stay_out_of_json_when_absent():
    timed = from_path("p", [[0, 0], [1, 0]], time_ms=0, times=[0.0, 0.5], waits=2)
    assert timed.times == [0.0, 0.5] and timed.metrics.waits == 2
    assert timed.to_json()["times"] == [0.0, 0.5] and timed.to_json()["metrics"]["waits"] == 2
    assert "times" not in from_path("p", [[0, 0], [1, 0]], time_ms=0).to_json()
    with pytest.raises(ValueError, match="1 times for 2 configurations"):
        from_path("p", [[0, 0], [1, 0]], time_ms=0, times=[0.0])
    assert PlanResult.model_validate(timed.to_json()).times == [0.0, 0.5]
