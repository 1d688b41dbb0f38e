"""A tab's playback clock (app.viewer.playback), without a viewer or a browser."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from app.viewer.periodic import Periodic
from app.viewer.playback import Playback

DURATION = 7.6  # s, a stored run


def stored() -> Playback:
    playback = Playback()
    playback.open_stored()
    return playback


def test_a_stored_run_plays_from_its_start_at_the_chosen_speed() -> None:
    playback = Playback(t_s=3.0, playing=False)
    playback.open_stored()
    assert (playback.t_s, playback.playing, playback.running) == (0.0, True, True)
    assert playback.advance(0.5, DURATION) == pytest.approx(0.5)
    playback.speed = 4.0
    assert playback.advance(0.5, DURATION) == pytest.approx(2.5)


def test_a_stored_run_stops_at_its_end_and_play_starts_it_again() -> None:
    playback = stored()
    assert playback.advance(DURATION + 3.0, DURATION) == DURATION
    assert not playback.playing and not playback.running
    assert playback.advance(1.0, DURATION) == DURATION
    playback.toggle(DURATION)
    assert (playback.t_s, playback.playing) == (0.0, True)


def test_pause_holds_the_time_and_play_resumes_from_it() -> None:
    playback = stored()
    playback.advance(2.0, DURATION)
    playback.toggle(DURATION)
    assert not playback.playing
    assert playback.advance(1.0, DURATION) == pytest.approx(2.0)
    playback.toggle(DURATION)
    assert playback.advance(1.0, DURATION) == pytest.approx(3.0)


def test_seek_goes_to_the_time_within_the_run_and_keeps_playing() -> None:
    playback = stored()
    playback.seek(-1.0)
    assert playback.t_s == 0.0
    playback.seek(4.0)
    assert playback.advance(0.25, DURATION) == pytest.approx(4.25)
    playback.seek(99.0)
    assert playback.advance(0.0, DURATION) == DURATION


def test_a_followed_live_run_shows_its_latest_frame_as_it_grows() -> None:
    playback = Playback()
    playback.open_live()
    assert playback.running and not playback.playing  # following reads as playing
    assert playback.advance(0.02, 1.0) == 1.0
    assert playback.advance(0.02, 1.5) == 1.5


def test_pausing_a_followed_live_run_stops_following_and_holds_the_frame() -> None:
    playback = Playback()
    playback.open_live()
    playback.advance(0.02, 2.0)
    playback.toggle(2.0)
    assert not playback.follow and not playback.running
    assert playback.advance(1.0, 3.0) == 2.0  # new frames arrive; the view holds
    playback.toggle(3.0)  # play: from the held frame, not the newest
    assert playback.advance(0.5, 3.0) == pytest.approx(2.5)


def test_a_live_run_played_to_its_newest_frame_waits_there_for_more() -> None:
    playback = Playback()
    playback.open_live()
    playback.seek(1.0)
    playback.toggle(2.0)
    assert playback.advance(5.0, 2.0) == 2.0
    assert playback.playing  # not stopped: the run goes on
    assert playback.advance(0.5, 4.0) == pytest.approx(2.5)


def test_seeking_a_live_run_stops_following_it() -> None:
    playback = Playback()
    playback.open_live()
    playback.seek(0.5)
    assert not playback.follow and not playback.running
    assert playback.advance(1.0, 3.0) == 0.5


def test_a_live_run_whose_result_arrives_keeps_the_time_shown() -> None:
    playback = Playback()
    playback.open_live()
    playback.advance(0.02, 5.0)
    playback.stored_at_last(4.9)  # the stored series ends a sample earlier
    assert not playback.live and not playback.running
    assert playback.t_s == 4.9
    playback.toggle(4.9)  # at the end: play starts it again
    assert (playback.t_s, playback.playing) == (0.0, True)


def test_opening_a_live_run_follows_it_again_from_the_start() -> None:
    playback = stored()
    playback.seek(3.0)
    playback.open_live()
    assert (playback.t_s, playback.follow, playback.live) == (0.0, True, True)


ACTIONS = st.one_of(
    st.tuples(st.just("advance"), st.floats(0.0, 5.0)),
    st.tuples(st.just("seek"), st.floats(-5.0, 20.0)),
    st.tuples(st.just("toggle"), st.just(0.0)),
    st.tuples(st.just("speed"), st.sampled_from([0.25, 0.5, 1.0, 2.0, 4.0])),
    st.tuples(st.just("follow"), st.booleans()),
    st.tuples(st.just("grow"), st.floats(0.0, 2.0)),
)


@given(live=st.booleans(), actions=st.lists(ACTIONS, max_size=30))
def test_the_clock_stays_within_the_run_and_only_moves_forward_when_running(
    live: bool, actions: list[tuple[str, float]]
) -> None:
    playback = Playback()
    if live:
        playback.open_live()
    else:
        playback.open_stored()
    duration = 3.0
    for name, value in actions:
        if name == "advance":
            before, running = playback.t_s, playback.running
            t_s = playback.advance(value, duration)
            assert 0.0 <= t_s <= duration
            if not running:
                assert t_s == min(before, duration)
            elif playback.playing:
                assert t_s >= min(before, duration)
        elif name == "seek":
            playback.seek(value)
        elif name == "toggle":
            playback.toggle(duration)
        elif name == "speed":
            playback.speed = value
        elif name == "follow":
            playback.follow = bool(value)
        elif playback.live:  # frames arrive
            duration += value


def test_a_period_is_due_once_per_period_until_reset() -> None:
    periodic = Periodic("trail", "plot")
    assert periodic.due("trail", 10.0, 0.2) and periodic.due("plot", 10.0, 0.5)
    assert not periodic.due("trail", 10.1, 0.2)
    assert periodic.due("trail", 10.2, 0.2)
    periodic.reset()
    assert periodic.due("plot", 10.3, 0.5)
