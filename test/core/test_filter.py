"""The averaging filter on crafted sequences (eq 3 and its block / sliding / adjacent queues)."""
import numpy as np
import pytest

from repatt_ros.core.gradient_filter import filter_reset, filter_update, make_filter_state
from repatt_ros.core.options import FILTER_ADJACENT as ADJACENT, FILTER_BLOCK as BLOCK, \
    FILTER_SLIDING as SLIDING


def run(seq, q, mode, k=0):
    f = make_filter_state(1, q)
    return [filter_update(f, 0, k, float(x), mode) for x in seq]


SEQ = [1.0, 3.0, 2.0, 5.0, 5.0, 4.0, 8.0, 6.0, 7.0, 7.0, 1.0, 0.0]


@pytest.mark.parametrize("mode", [BLOCK, SLIDING, ADJACENT])
def test_q1_is_eq3(mode):
    g = run(SEQ, 1, mode)
    assert g[0] == 0.0   # no previous reading yet
    assert g[1:] == pytest.approx(np.diff(SEQ).tolist())


def test_block_q3_new_gradient_every_three_steps_held_between():
    g = run(SEQ, 3, BLOCK)
    m = [np.mean(SEQ[0:3]), np.mean(SEQ[3:6]), np.mean(SEQ[6:9]), np.mean(SEQ[9:12])]
    # blocks: (1,3,2)=2, (5,5,4)=4.667, (8,6,7)=7, (7,1,0)=2.667
    assert g[:5] == [0.0] * 5
    assert g[5] == pytest.approx(m[1] - m[0]) and g[6] == g[7] == g[5]
    assert g[8] == pytest.approx(m[2] - m[1]) and g[9] == g[10] == g[8]
    assert g[11] == pytest.approx(m[3] - m[2])
    assert g[11] == pytest.approx(8.0 / 3.0 - 21.0 / 3.0)


def test_sliding_q3_is_difference_of_overlapping_means():
    g = run(SEQ, 3, SLIDING)
    assert g[:3] == [0.0] * 3
    for t in range(3, len(SEQ)):
        cur = np.mean(SEQ[t - 2:t + 1])
        prev = np.mean(SEQ[t - 3:t])
        assert g[t] == pytest.approx(cur - prev)


def test_block_and_sliding_differ_for_q_above_one():
    assert run(SEQ, 3, BLOCK) != pytest.approx(run(SEQ, 3, SLIDING))


def test_constant_signal_gives_zero_gradient_and_noise_is_averaged():
    rng = np.random.default_rng(0)
    noisy = 100.0 * (1 - 0.06 * rng.standard_normal(4000))
    g1 = np.array(run(noisy, 1, BLOCK)[1:])
    g40 = np.array(run(noisy, 40, BLOCK)[80:])
    assert np.std(g40) < np.std(g1) / 5      # averaging 40 readings shrinks the noise ~ sqrt(40) x
    assert run([5.0] * 20, 4, BLOCK) == [0.0] * 20


def test_reset_restarts_the_queues_and_types_are_independent():
    f = make_filter_state(2, 2)
    for x in (1.0, 1.0, 3.0, 3.0):
        filter_update(f, 1, 0, x, BLOCK)
    assert f.gradient[1, 0] == pytest.approx(2.0)
    assert f.gradient[1, 1] == 0.0 and f.gradient[0, 0] == 0.0
    filter_reset(f, 1)
    assert filter_update(f, 1, 0, 10.0, BLOCK) == 0.0
    assert filter_update(f, 1, 0, 10.0, BLOCK) == 0.0   # one block only: no gradient yet
    filter_update(f, 1, 0, 12.0, BLOCK)
    assert filter_update(f, 1, 0, 12.0, BLOCK) == pytest.approx(2.0)


def test_queue_must_be_positive():
    with pytest.raises(ValueError):
        make_filter_state(1, 0)


def test_adjacent_q3_is_the_last_three_against_the_three_before_every_step():
    g = run(SEQ, 3, ADJACENT)
    assert g[:5] == [0.0] * 5          # the first gradient needs 2Q = 6 readings
    # by hand: t = 5: (5+5+4)/3 - (1+3+2)/3 = 14/3 - 2; t = 6: (5+4+8)/3 - (3+2+5)/3 = 17/3 - 10/3
    assert g[5] == pytest.approx(14.0 / 3.0 - 2.0)
    assert g[6] == pytest.approx(17.0 / 3.0 - 10.0 / 3.0)
    for t in range(5, len(SEQ)):
        assert g[t] == pytest.approx(np.mean(SEQ[t - 2:t + 1]) - np.mean(SEQ[t - 5:t - 2]))


def test_adjacent_q2_by_hand_and_equal_to_block_where_a_block_completes():
    seq = [1.0, 2.0, 4.0, 8.0, 16.0, 32.0]
    # (4+8)/2 - (1+2)/2 = 4.5, (8+16)/2 - (2+4)/2 = 9, (16+32)/2 - (4+8)/2 = 18
    assert run(seq, 2, ADJACENT) == [0.0, 0.0, 0.0, 4.5, 9.0, 18.0]
    block = run(seq, 2, BLOCK)
    adjacent = run(seq, 2, ADJACENT)
    assert [adjacent[t] for t in (3, 5)] == [block[t] for t in (3, 5)]
    assert adjacent[4] != block[4]     # new every step, where block holds its last value


def test_adjacent_reset_needs_2q_new_readings():
    f = make_filter_state(1, 2)
    for x in (1.0, 1.0, 3.0, 3.0):
        filter_update(f, 0, 0, x, ADJACENT)
    assert f.gradient[0, 0] == pytest.approx(2.0)
    filter_reset(f, 0)
    got = [filter_update(f, 0, 0, x, ADJACENT) for x in (10.0, 10.0, 10.0, 14.0)]
    assert got == [0.0, 0.0, 0.0, pytest.approx(2.0)]   # (10+14)/2 - (10+10)/2, no old reading


def test_sliding_is_unchanged_by_the_longer_ring():
    """The ring holds 2Q readings for ``adjacent``; sliding still reads x[t - Q] exactly."""
    rng = np.random.default_rng(4)
    seq = rng.normal(50.0, 3.0, 200)
    for q in (1, 2, 5, 40):
        g = run(seq, q, SLIDING)
        assert g[:q] == [0.0] * q
        assert g[q:] == [(seq[t] - seq[t - q]) / q for t in range(q, len(seq))]   # bit for bit
