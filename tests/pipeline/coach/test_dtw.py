"""DTW of the coach against a brute-force reference, and its invariants."""

import math

import numpy as np
import pytest

from pipeline.coach.dtw import (
    SCREEN_FRAMES,
    TemplateBank,
    _screen,
    aligned_dtw,
    nearest,
    paper_dtw,
    resample,
)

INF = math.inf


# --- brute-force reference: the textbook O(n·m) loop with path backtracking -----------------


def _reference(cost, band):
    """D and the path of DTW over an n×m cost table; ties: diagonal, then j − 1, then i − 1."""
    n, m = len(cost), len(cost[0])
    acc = [[INF] * (m + 1) for _ in range(n + 1)]
    acc[0][0] = 0.0
    for i in range(n):
        for j in range(m):
            if band is None or band[0] <= i - j <= band[1]:
                acc[i + 1][j + 1] = cost[i][j] + min(acc[i][j], acc[i][j + 1], acc[i + 1][j])
    i, j, path = n, m, []
    while (i, j) != (0, 0):
        path.append((i - 1, j - 1))
        diag, left, up = acc[i - 1][j - 1], acc[i][j - 1], acc[i - 1][j]
        if diag <= left and diag <= up:
            i, j = i - 1, j - 1
        elif left <= up:
            j -= 1
        else:
            i -= 1
    return acc[n][m], path[::-1]


def _band(window, n, m):
    if window is None:
        return None
    w = math.ceil(window * max(n, m)) if isinstance(window, float) else window
    return min(0, n - m) - w, max(0, n - m) + w


def _weights(w, a, b):
    seen = [not (np.isnan(a[:, j]).all() or np.isnan(b[:, j]).all()) for j in range(len(w))]
    w = [wj if s else 0.0 for wj, s in zip(w, seen, strict=True)]
    return [wj / sum(w) for wj in w]


def _ref_paper(a, b, w, window):
    w = _weights(w, a, b)
    value, per = 0.0, []
    for j, wj in enumerate(w):
        if wj == 0:
            per.append(math.nan)
            continue
        cost = [[0.0 if math.isnan(x - y) else abs(x - y) for y in b[:, j]] for x in a[:, j]]
        dist, path = _reference(cost, _band(window, len(a), len(b)))
        per.append(dist / len(path))
        value += wj * per[-1]
    return value, per


def _squared(w, ra, rb):
    """Σ w_j (a_j − b_j)² over the channels present in both frames."""
    pairs = zip(w, ra, rb, strict=True)
    return sum(wj * (x - y) ** 2 for wj, x, y in pairs if not (math.isnan(x) or math.isnan(y)))


def _ref_aligned(a, b, w, window):
    w = _weights(w, a, b)
    cost = [[_squared(w, ra, rb) for rb in b] for ra in a]
    dist, path = _reference(cost, _band(window, len(a), len(b)))
    mean_abs, mean_diff = [], []
    for c in range(a.shape[1]):
        d = [a[i, c] - b[j, c] for i, j in path if not math.isnan(a[i, c] - b[j, c])]
        mean_abs.append(sum(abs(x) for x in d) / len(d) if d and w[c] > 0 else math.nan)
        mean_diff.append(sum(d) / len(d) if d and w[c] > 0 else math.nan)
    return dist / len(path), path, mean_abs, mean_diff


def _random_case(seed):
    rng = np.random.default_rng(seed)
    n, m, c = int(rng.integers(2, 13)), int(rng.integers(2, 13)), int(rng.integers(1, 5))
    a, b = rng.normal(size=(n, c)), rng.normal(size=(m, c))
    if seed % 2:  # sprinkle missing values: the own kernel
        a[rng.random(a.shape) < 0.15] = np.nan
        b[rng.random(b.shape) < 0.15] = np.nan
    w = rng.uniform(0.1, 2.0, c)
    window = [None, 0, 1, 3, 0.25][seed % 5]
    return a, b, w, window


# --- against the reference -------------------------------------------------------------------


@pytest.mark.parametrize("seed", range(60))
def test_paper_dtw_matches_brute_force(seed):
    a, b, w, window = _random_case(seed)
    got = paper_dtw(a, b, w, window=window)
    value, per = _ref_paper(a, b, w, window)
    assert got.valid
    np.testing.assert_allclose(got.value, value, rtol=1e-10)
    np.testing.assert_allclose(got.per_channel, per, rtol=1e-10)


@pytest.mark.parametrize("seed", range(60))
def test_aligned_dtw_matches_brute_force(seed):
    a, b, w, window = _random_case(seed)
    got = aligned_dtw(a, b, w, window=window)
    value, path, mean_abs, mean_diff = _ref_aligned(a, b, w, window)
    assert got.valid
    np.testing.assert_allclose(got.value, value, rtol=1e-10)
    assert got.path.tolist() == [list(p) for p in path]
    np.testing.assert_allclose(got.mean_abs_diff, mean_abs, rtol=1e-10)
    np.testing.assert_allclose(got.mean_diff, mean_diff, rtol=1e-10)


@pytest.mark.parametrize("with_gaps", [False, True])
def test_three_times_longer_template_matches_brute_force_with_a_narrow_window(with_gaps):
    rng = np.random.default_rng(7)
    a, b, w = rng.normal(size=(28, 3)), rng.normal(size=(90, 3)), np.ones(3)
    if with_gaps:
        a[[3, 4, 20], [0, 0, 2]] = np.nan
        b[40:44, 1] = np.nan
    for window in (None, 0, 0.1):
        got = aligned_dtw(a, b, w, window=window)
        value, path, _, _ = _ref_aligned(a, b, w, window)
        np.testing.assert_allclose(got.value, value, rtol=1e-10)
        assert got.path.tolist() == [list(p) for p in path]
        np.testing.assert_allclose(
            paper_dtw(a, b, w, window=window).value, _ref_paper(a, b, w, window)[0], rtol=1e-10
        )


# --- invariants ------------------------------------------------------------------------------


def _curve(n, phase=0.0):
    t = np.linspace(0, 1, n)
    # one rep: down and up, a second channel leading the first; phase changes all three
    return np.stack(
        [
            (1 + 0.5 * phase) * np.sin(np.pi * t) ** 2,
            np.sin(np.pi * t + 0.3 + phase),
            (1 + phase) * t * (1 - t),
        ],
        1,
    )


@pytest.mark.parametrize("with_gaps", [False, True])
def test_identical_sequences_give_zero(with_gaps):
    a = _curve(40)
    if with_gaps:
        a[5, 1] = np.nan
    assert paper_dtw(a, a, np.ones(3)).value == pytest.approx(0, abs=1e-15)
    al = aligned_dtw(a, a, np.ones(3))
    assert al.value == pytest.approx(0, abs=1e-15)
    assert al.path.tolist() == [[i, i] for i in range(40)]


def test_time_stretched_copies_are_near_zero_a_different_curve_is_not():
    w = np.array([1.0, 1.0, 2.0])
    rep = _curve(60)
    other = _curve(60, phase=1.0)
    for measure in (paper_dtw, aligned_dtw):
        different = measure(rep, other, w).value
        for factor in (2, 3):
            assert measure(rep, _curve(60 * factor), w).value < 0.05 * different
            assert measure(_curve(60 * factor), rep, w, window=0.1).value < 0.05 * different


def test_28_to_180_frames_align_end_to_end_inside_a_band():
    rep, template = _curve(28), _curve(180)
    for window in (None, 0, 0.05):
        al = aligned_dtw(rep, template, np.ones(3), window=window)
        assert al.path[0].tolist() == [0, 0] and al.path[-1].tolist() == [27, 179]
        assert np.all(np.diff(al.path, axis=0) >= 0)
        assert np.isfinite(al.value) and np.isfinite(paper_dtw(rep, template, np.ones(3)).value)


def test_symmetric_in_its_arguments():
    rng = np.random.default_rng(3)
    a, b, w = rng.normal(size=(17, 4)), rng.normal(size=(11, 4)), rng.uniform(0.5, 1, 4)
    for window in (None, 2):
        ab, ba = aligned_dtw(a, b, w, window=window), aligned_dtw(b, a, w, window=window)
        assert ab.value == pytest.approx(ba.value, rel=1e-12)
        assert ab.path.tolist() == ba.path[:, ::-1].tolist()
        np.testing.assert_allclose(ab.mean_diff, -ba.mean_diff, rtol=1e-12)
        np.testing.assert_allclose(ab.mean_abs_diff, ba.mean_abs_diff, rtol=1e-12)
        pa, pb = paper_dtw(a, b, w, window=window), paper_dtw(b, a, w, window=window)
        np.testing.assert_allclose(pa.per_channel, pb.per_channel, rtol=1e-12)


def test_signed_difference_says_which_side_the_rep_is_on():
    template = _curve(50)
    for offset in (0.2, -0.2):
        rep = template.copy()
        rep[:, 0] += offset  # channel 0 goes further (or less far), everywhere
        al = aligned_dtw(rep, template, np.ones(3))
        # warping absorbs part of an offset, never its sign
        assert np.sign(al.mean_diff[0]) == np.sign(offset) and abs(al.mean_diff[0]) > 0.05
        assert int(np.argmax(al.mean_abs_diff)) == 0
        assert int(np.argmax(paper_dtw(rep, template, np.ones(3)).per_channel)) == 0


def test_weights_are_renormalised():
    rng = np.random.default_rng(5)
    a, b, w = rng.normal(size=(12, 3)), rng.normal(size=(9, 3)), np.array([1.0, 2.0, 3.0])
    for measure in (paper_dtw, aligned_dtw):
        one, seven = measure(a, b, w), measure(a, b, 7 * w)
        assert one.value == pytest.approx(seven.value, rel=1e-12)
        np.testing.assert_allclose(one.weights, w / 6)
    only = paper_dtw(a, b, np.array([0.0, 1.0, 0.0]))
    assert only.value == pytest.approx(only.per_channel[1])
    assert np.isnan(only.per_channel[[0, 2]]).all()


# --- missing values --------------------------------------------------------------------------


def test_a_missing_value_contributes_nothing_at_that_step():
    a = np.array([[0.0], [5.0], [0.0]])
    b = np.zeros((3, 1))
    assert paper_dtw(a, b, [1.0]).value > 1
    a[1, 0] = np.nan
    assert paper_dtw(a, b, [1.0]).value == 0
    al = aligned_dtw(a, b, [1.0])
    assert al.value == 0 and al.mean_abs_diff[0] == 0


def test_an_all_missing_channel_gets_weight_zero():
    rng = np.random.default_rng(9)
    a, b, w = rng.normal(size=(14, 3)), rng.normal(size=(10, 3)), np.array([1.0, 1.0, 2.0])
    holed = a.copy()
    holed[:, 1] = np.nan
    for measure in (paper_dtw, aligned_dtw):
        got, dropped = measure(holed, b, w), measure(a[:, [0, 2]], b[:, [0, 2]], w[[0, 2]])
        assert got.valid and got.value == pytest.approx(dropped.value, rel=1e-12)
        np.testing.assert_allclose(got.weights, [1 / 3, 0, 2 / 3])
    assert np.isnan(paper_dtw(holed, b, w).per_channel[1])
    assert np.isnan(aligned_dtw(b, holed, w).mean_diff[1])


def test_nothing_comparable_gives_nan_and_a_flag():
    a, b = np.full((6, 2), np.nan), np.ones((8, 2))
    b2 = np.ones((8, 2))
    b2[:, 1] = np.nan
    a2 = np.ones((6, 2))
    a2[:, 0] = np.nan  # channel 0 missing in a, channel 1 in b: nothing shared
    for x, y in ((a, b), (b, a), (a2, b2)):
        got = paper_dtw(x, y, [1.0, 1.0])
        assert not got.valid and math.isnan(got.value) and np.isnan(got.per_channel).all()
        al = aligned_dtw(x, y, [1.0, 1.0], max_value=1.0)
        assert not al.valid and math.isnan(al.value) and al.path.shape == (0, 2)
    assert nearest(a2, [b2, b2], [1.0, 1.0]) == ()


# --- early abandoning ------------------------------------------------------------------------


@pytest.mark.parametrize("seed", range(16))
def test_abandons_exactly_when_the_value_exceeds_max_value(seed):
    a, b, w, window = _random_case(seed)
    true = aligned_dtw(a, b, w, window=window).value
    for factor in (0.2, 0.9, 0.999999, 1.0, 1.000001, 3.0):
        got = aligned_dtw(a, b, w, window=window, max_value=true * factor)
        if true > true * factor:
            assert got.value == INF and got.path.shape == (0, 2)
        else:
            assert got.value == true
    assert aligned_dtw(a, b, w, window=window, max_value=0.0).value == (INF if true > 0 else 0)


# --- resample and nearest --------------------------------------------------------------------


def test_resample_is_linear_in_time_and_keeps_the_ends():
    seq = np.stack([np.arange(10.0), 2 * np.arange(10.0)], 1)
    out = resample(seq, 19)
    np.testing.assert_allclose(out[:, 0], np.arange(19) / 2)
    np.testing.assert_allclose(out[:, 1], np.arange(19.0))
    np.testing.assert_allclose(resample(seq, 4)[[0, -1]], seq[[0, -1]])


def test_resample_leaves_out_a_missing_neighbour():
    seq = np.array([[0.0], [np.nan], [2.0], [np.nan], [np.nan], [5.0]])
    out = resample(seq, 11)[:, 0]  # samples at 0, 0.5, 1, 1.5, …, 5
    np.testing.assert_array_equal(np.isnan(out), [0, 0, 1, 0, 0, 0, 1, 1, 1, 0, 0])
    assert out[1] == 0 and out[3] == 2 and out[9] == 5 and out[10] == 5


def _ref_screen(a, b, w):
    """√D of dependent DTW between the two resampled to the screen's length and scaled by
    √w, a value missing in one taken from the other (0 where both miss it)."""
    x, y = (resample(s, SCREEN_FRAMES) * np.sqrt(w) for s in (a, b))
    x, y = np.where(np.isnan(x), y, x), np.where(np.isnan(y), x, y)
    x, y = np.nan_to_num(x), np.nan_to_num(y)
    cost = [[float(((xi - yj) ** 2).sum()) for yj in y] for xi in x]
    return math.sqrt(_reference(cost, None)[0])


@pytest.mark.parametrize("with_gaps", [False, True])
def test_the_screen_matches_its_brute_force_definition(with_gaps):
    rng = np.random.default_rng(5)
    rep = _curve(70, phase=0.4)
    templates = [_curve(int(rng.integers(2, 150)), phase=p) for p in rng.uniform(0, 3, 9)]
    w = np.array([0.5, 0.0, 2.0])  # a channel left out by its weight
    if with_gaps:
        for seq in (rep, *templates):
            seq[rng.random(seq.shape) < 0.2] = np.nan
        templates[0][:, 2] = np.nan  # a channel one template never has
    expected = [_ref_screen(rep[:, [0, 2]], t[:, [0, 2]], w[[0, 2]]) for t in templates]
    np.testing.assert_allclose(_screen(rep, TemplateBank(templates), w), expected, rtol=1e-12)


@pytest.mark.parametrize("with_gaps", [False, True])
def test_nearest_finds_the_stretched_template_and_agrees_with_exhaustive(with_gaps):
    rng = np.random.default_rng(11)
    phases = np.linspace(0, 3, 12)
    templates = [_curve(int(rng.integers(30, 90)), phase=p) for p in phases]
    w = np.ones(3)
    for target in (0, 5, 11):
        rep = _curve(2 * len(templates[target]), phase=phases[target])
        if with_gaps:
            rep[rng.integers(0, len(rep), 4), rng.integers(0, 3, 4)] = np.nan
            rep[10:14] = np.nan  # a few frames lost entirely
        found = nearest(rep, templates, w)
        assert [m.index for m in found] == [target]
        every = nearest(rep, templates, w, k=4, keep=len(templates))
        exhaustive = sorted(range(12), key=lambda i: aligned_dtw(rep, templates[i], w).value)
        assert [m.index for m in every] == exhaustive[:4]
        values = [m.alignment.value for m in every]
        assert values == sorted(values) and values[0] == found[0].alignment.value
        banded = nearest(rep, templates, w, k=3, keep=len(templates), window=0.1)
        expected = [aligned_dtw(rep, templates[m.index], w, window=0.1).value for m in banded]
        assert [m.alignment.value for m in banded] == pytest.approx(sorted(expected), rel=1e-12)
        assert [m.alignment.value for m in banded] == pytest.approx(
            sorted(aligned_dtw(rep, t, w, window=0.1).value for t in templates)[:3], rel=1e-12
        )
    assert nearest(_curve(40), [], w) == ()


def test_a_bank_of_templates_finds_what_the_templates_find():
    """The coach searches banks built once; they must answer as the plain list does."""
    rng = np.random.default_rng(12)
    templates = [_curve(int(rng.integers(2, 120)), phase=p) for p in rng.uniform(0, 3, 15)]
    for t in templates[::3]:
        t[rng.random(t.shape) < 0.2] = np.nan
    bank = TemplateBank(templates)
    assert len(bank) == 15 and bank.channels == 3
    w = np.array([1.0, 0.0, 0.5])
    for phase in rng.uniform(0, 3, 6):
        rep = _curve(int(rng.integers(20, 150)), phase=phase)
        for k, keep in ((1, 8), (3, 15)):
            plain, banked = (
                nearest(rep, templates, w, k=k, keep=keep),
                nearest(rep, bank, w, k=k, keep=keep),
            )
            assert [(m.index, m.alignment.value) for m in banked] == [
                (m.index, m.alignment.value) for m in plain
            ]
    part = [11, 0, 6, 3]  # a subset answers as a bank of those templates, in that order
    for phase in rng.uniform(0, 3, 4):
        rep = _curve(int(rng.integers(20, 150)), phase=phase)
        for k, keep in ((1, 2), (2, 4)):
            direct = nearest(rep, TemplateBank([templates[i] for i in part]), w, k=k, keep=keep)
            subset = nearest(rep, bank.subset(part), w, k=k, keep=keep)
            assert [(m.index, m.alignment.value) for m in subset] == [
                (m.index, m.alignment.value) for m in direct
            ]
    assert len(bank.subset([])) == 0 and nearest(_curve(40), bank.subset([]), w) == ()
    with pytest.raises(ValueError, match=r"the bank's templates have 3 channels, a has \(40, 2\)"):
        nearest(_curve(40)[:, :2], bank, w[:2])
    with pytest.raises(ValueError, match=r"templates\[1\] has shape \(5, 2\)"):
        TemplateBank([_curve(10), np.zeros((5, 2))])
    assert nearest(_curve(40), TemplateBank([]), w) == ()


# --- bad input -------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("a", "b", "w", "match"),
    [
        (np.zeros(5), np.zeros((5, 1)), [1.0], r"a must be \(frames, channels\), got shape \(5,\)"),
        (np.zeros((0, 2)), np.zeros((5, 2)), [1, 1], r"a needs at least 2 frames.*\(0, 2\)"),
        (np.zeros((4, 2)), np.zeros((1, 2)), [1, 1], r"b needs at least 2 frames.*\(1, 2\)"),
        (np.zeros((4, 2)), np.zeros((5, 3)), [1, 1], r"b has shape \(5, 3\).*\(4, 2\)"),
        (np.zeros((4, 2)), np.zeros((5, 2)), [1.0], r"weights must have shape \(2,\), got \(1,\)"),
        (np.zeros((4, 2)), np.zeros((5, 2)), [1, -1], r"finite and ≥ 0"),
        (np.zeros((4, 2)), np.zeros((5, 2)), [0, 0], r"sum to 0"),
        (np.full((4, 1), np.inf), np.zeros((5, 1)), [1], r"a \(4, 1\) holds ±inf"),
    ],
)
def test_bad_input_is_a_value_error_quoting_the_shapes(a, b, w, match):
    for measure in (paper_dtw, aligned_dtw):
        with pytest.raises(ValueError, match=match):
            measure(a, b, w)


def test_bad_options_are_value_errors():
    a, b, w = np.zeros((4, 1)), np.zeros((5, 1)), [1.0]
    for window in (-1, 1.5, True, "3"):
        with pytest.raises(ValueError, match="window"):
            paper_dtw(a, b, w, window=window)
    with pytest.raises(ValueError, match="max_value"):
        aligned_dtw(a, b, w, max_value=-1.0)
    with pytest.raises(ValueError, match="n must be an int ≥ 2"):
        resample(a, 1)
    with pytest.raises(ValueError, match=r"templates\[1\] has shape \(5, 2\)"):
        nearest(a, [b, np.zeros((5, 2))], w)
    with pytest.raises(ValueError, match="keep must be an int ≥ 3"):
        nearest(a, [b], w, k=3, keep=2)
