"""The photon map: k-NN and the ball against brute force in NumPy, the
estimates against their formula (photonmap.h) over the same photons."""

import numpy as np
import pytest

import qmcgi


def random_photons(n, seed):
    rng = np.random.default_rng(seed)
    pos = rng.random((n, 3)).astype(np.float32)
    dirs = rng.normal(size=(n, 3)).astype(np.float32)
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    pw = rng.random((n, 3)).astype(np.float32)
    return pos, dirs, pw


def brute_dist2(pos, c):
    # as the C code: float differences, float sum of squares
    d = c.astype(np.float32) - pos
    return (d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1]) + d[:, 2] * d[:, 2]


@pytest.fixture(scope="module", params=["compact", "full"])
def pmap(request):
    pos, dirs, pw = random_photons(3000, 1)
    return qmcgi.PhotonMap(pos, dirs, pw, mode=request.param), pos


def test_positions_kept(pmap):
    pm, pos = pmap
    assert len(pm) == len(pos)
    # the map reorders the photons (heap order), positions stay exact
    a = pm.positions
    assert np.array_equal(a[np.lexsort(a.T)], pos[np.lexsort(pos.T)])


def test_knn_equals_brute_force(pmap):
    pm, _ = pmap
    pos = pm.positions  # the map's order, which the indices index
    q = np.random.default_rng(2).random((300, 3)).astype(np.float32)
    for k, max_r in [(1, np.inf), (16, np.inf), (16, 0.05)]:
        idx, d2 = pm.knn(q, k, max_r=max_r)
        assert idx.shape == (300, k) and d2.shape == (300, k)
        for j in range(len(q)):
            bd = brute_dist2(pos, q[j])
            inside = np.flatnonzero(bd <= np.float32(max_r) ** 2)
            want = inside[np.argsort(bd[inside], kind="stable")][:k]
            f = len(want)
            assert np.array_equal(d2[j, :f], bd[want])
            # the same photons (random positions: no ties)
            assert set(idx[j, :f]) == set(want)
            assert np.all(idx[j, f:] == -1) and np.all(np.isinf(d2[j, f:]))


def test_ball_equals_brute_force(pmap):
    pm, _ = pmap
    pos = pm.positions
    q = np.random.default_rng(3).random((200, 3)).astype(np.float32)
    idx, d2 = pm.ball(q, 0.08)
    assert len(idx) == 200
    for j in range(len(q)):
        bd = brute_dist2(pos, q[j])
        want = np.flatnonzero(bd <= np.float32(0.08) * np.float32(0.08))
        assert sorted(idx[j]) == sorted(want)
        assert np.array_equal(d2[j], bd[idx[j]])
        assert np.all(np.diff(d2[j]) >= 0)
    one_i, one_d = pm.ball(q[0], 0.08)
    assert np.array_equal(one_i, idx[0]) and np.array_equal(one_d, d2[0])


def test_knn_more_than_photons():
    pos, dirs, pw = random_photons(5, 4)
    pm = qmcgi.PhotonMap(pos, dirs, pw)
    idx, d2 = pm.knn([0.5, 0.5, 0.5], 8)
    assert sorted(idx[:5]) == list(range(5)) and list(idx[5:]) == [-1] * 3
    empty = qmcgi.PhotonMap(np.zeros((0, 3)), np.zeros((0, 3)), np.zeros((0, 3)))
    i, d = empty.knn(np.zeros((2, 3)), 3)
    assert np.all(i == -1)
    assert len(empty.ball([0, 0, 0], 1.0)[0]) == 0


def test_estimates_equal_their_formula():
    pos, dirs, pw = random_photons(4000, 5)
    pm = qmcgi.PhotonMap(pos, dirs, pw, mode="full")
    P, D, W = pm.positions, pm.directions, pm.powers
    x = np.array([[0.5, 0.5, 0.5], [0.3, 0.6, 0.2]], dtype=np.float32)
    n = np.array([0.0, 0.0, 1.0], dtype=np.float32)
    r, tol = np.float32(0.2), 0.25
    E, used = pm.irradiance_estimate(x, n, radius=r)
    L, used_l = pm.radiance_estimate(x, n, [0, 0, 1], radius=r)
    for j in range(2):
        bd = brute_dist2(P, x[j])
        ok = ((bd <= r * r) & (D @ n < 0)
              & (np.abs((P - x[j]) @ n) <= tol * r))
        want = W[ok].astype(np.float64).sum(axis=0) / (np.pi * float(r) ** 2)
        assert used[j] == ok.sum() > 0
        assert E[j] == pytest.approx(want, rel=1e-6)
        assert L[j] == pytest.approx(want / np.pi, rel=1e-6)
        assert used_l[j] == used[j]
    # k nearest: Jensen's adaptive radius (the k-th distance)
    Ek, usedk = pm.irradiance_estimate(x[0], n, radius=0.5, k=50)
    assert 0 < usedk <= 50 and np.all(Ek > 0)


def test_save_load(tmp_path, pmap):
    pm, _ = pmap
    path = tmp_path / "map.qpm"
    pm.save(path)
    back = qmcgi.PhotonMap.load(str(path))
    assert back.mode == pm.mode and len(back) == len(pm)
    assert np.array_equal(back.positions, pm.positions)
    assert np.array_equal(back.powers, pm.powers)
    q = np.random.default_rng(6).random((20, 3))
    for a, b in zip(back.knn(q, 5), pm.knn(q, 5)):
        assert np.array_equal(a, b)


def test_load_errors(tmp_path):
    with pytest.raises(qmcgi.QmcError) as e:
        qmcgi.PhotonMap.load(tmp_path / "missing.qpm")
    assert e.value.status_name == "QMC_ERR_IO"
    assert "missing.qpm" in str(e.value)
    bad = tmp_path / "bad.qpm"
    bad.write_bytes(b"QMCPHMAP" + bytes(40))
    with pytest.raises(qmcgi.QmcError) as e:
        qmcgi.PhotonMap.load(bad)
    assert e.value.status_name == "QMC_ERR_PARSE"
    assert e.value.file.endswith("bad.qpm") and str(e.value).startswith(e.value.file)
    with pytest.raises(qmcgi.QmcError) as e:
        pm = qmcgi.PhotonMap(*random_photons(3, 7))
        pm.save(tmp_path / "no" / "such" / "dir.qpm")
    assert e.value.status_name == "QMC_ERR_IO"


def test_bad_arguments():
    pos, dirs, pw = random_photons(10, 8)
    with pytest.raises(ValueError):
        qmcgi.PhotonMap(pos[:, :2], dirs, pw)
    with pytest.raises(ValueError):
        qmcgi.PhotonMap(pos, dirs[:9], pw)
    bad = pos.copy()
    bad[3, 1] = np.nan
    with pytest.raises(ValueError):
        qmcgi.PhotonMap(bad, dirs, pw)
    with pytest.raises(ValueError):
        qmcgi.PhotonMap(pos * 1e39, dirs, pw)  # beyond float: inf
    zero = dirs.copy()
    zero[0] = 0
    with pytest.raises(ValueError):
        qmcgi.PhotonMap(pos, zero, pw)
    with pytest.raises(ValueError):
        qmcgi.PhotonMap(pos, dirs, -pw)
    with pytest.raises(TypeError):
        qmcgi.PhotonMap("photons", dirs, pw)
    with pytest.raises(ValueError):
        qmcgi.PhotonMap(pos, dirs, pw, flags=np.full(10, 256))  # compact: 8 bits
    qmcgi.PhotonMap(pos, dirs, pw, flags=np.full(10, 256), mode="full")
    with pytest.raises(ValueError):
        qmcgi.PhotonMap(pos, dirs, pw, mode="tiny")
    pm = qmcgi.PhotonMap(pos, dirs, pw)
    with pytest.raises(ValueError):
        pm.knn(np.zeros((2, 2)), 3)
    with pytest.raises(ValueError):
        pm.knn([0, 0, 0], -1)
    with pytest.raises(TypeError):
        pm.knn([0, 0, 0], 1.5)
    with pytest.raises(ValueError):
        pm.knn([0, 0, 0], 1, max_r=-1)
    with pytest.raises(ValueError):
        pm.knn([np.nan, 0, 0], 1)
    with pytest.raises(ValueError):
        pm.ball([0, 0, 0], np.nan)
    # unbounded, as in the C API: every photon, nearest first
    bi, bd = pm.ball([0.5, 0.5, 0.5], np.inf)
    pos_m = pm.positions
    want = brute_dist2(pos_m, np.array([0.5, 0.5, 0.5], dtype=np.float32))
    assert len(bi) == len(pm) and np.array_equal(bd, np.sort(want))
    assert np.array_equal(bd, want[bi])
    ki, kd = pm.knn([0.5, 0.5, 0.5], 7, max_r=np.inf)
    assert np.array_equal(kd, bd[:7])
    with pytest.raises(ValueError):
        pm.ball([0, 0, 0], -np.inf)
    with pytest.raises(ValueError):
        pm.irradiance_estimate([0, 0, 0], [0, 0, 1], radius=0)
    with pytest.raises(ValueError):
        pm.irradiance_estimate([0, 0, 0], [0, 0, 1], kernel="tri")
    with pytest.raises(qmcgi.QmcValueError):
        pm.irradiance_estimate([0, 0, 0], [0, 0, 0])  # zero normal: the library
