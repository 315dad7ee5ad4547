"""The orientation table against closed forms (issue 3)."""

import numpy as np
import pytest

import polarplane as pp


def _uniform(dome, lum, hours=2):
    return np.full((hours, dome.vertices.shape[0], 3), lum)


@pytest.fixture(scope="module")
def dome():
    return pp.SkyDome(4)


def test_grid_and_shapes(dome):
    t = pp.OrientationTable(dome, _uniform(dome, 1.0), np.zeros(2), 0.2, stacks=3, slices=8)
    assert t.normals.shape == (7 * 8, 3)
    assert np.allclose(np.linalg.norm(t.normals, axis=1), 1.0)
    assert np.allclose(t.normals[0], [0, 0, 1]) and np.allclose(t.normals[-1], [0, 0, -1])
    theta, phi = t.angles_deg[t.index(2, 3)]
    assert theta == pytest.approx(60.0) and phi == pytest.approx(135.0)
    assert t.illuminance.shape == (56, 2)
    assert t.sector_luminance(0).shape == (32 * 64, 2, 3)


def test_uniform_sky_upward_normal_is_pi_l(dome):
    t = pp.OrientationTable(dome, _uniform(dome, 1234.0), [1e5, 1e5], 0.3, stacks=3, slices=8)
    assert t.illuminance[0] == pytest.approx(np.pi * 1234.0, rel=1e-12)


def test_vertical_normal_black_ground_is_half(dome):
    t = pp.OrientationTable(dome, _uniform(dome, 1000.0), [5e4, 5e4], 0.0, stacks=3, slices=8)
    for j in range(8):
        assert t.illuminance[t.index(3, j)] == pytest.approx(np.pi * 500.0, rel=1e-12)
    # Interpolated at an arbitrary horizontal normal: still half.
    e = t.interpolate_illuminance([[np.cos(0.3), np.sin(0.3), 0.0]])
    assert e[0] == pytest.approx(np.pi * 500.0, rel=1e-12)


def test_ground_only_for_the_nadir(dome):
    t = pp.OrientationTable(dome, _uniform(dome, 1000.0), [4e4, 6e4], 0.25, stacks=3, slices=8)
    # A leaf facing straight down sees albedo * E / pi over the whole plane: albedo * E.
    assert t.illuminance[-1] == pytest.approx([1e4, 1.5e4], rel=1e-12)


def test_interpolated_illuminance_reproduces_grid_and_blends(dome):
    vals = np.repeat((1000.0 + 4000.0 * np.clip(dome.vertices[:, :1], 0, None))[None], 1, 0)
    vals = np.repeat(vals, 3, axis=2)
    t = pp.OrientationTable(dome, vals, [3e4], 0.2, stacks=6, slices=12)
    assert np.allclose(t.interpolate_illuminance(t.normals), t.illuminance, rtol=1e-12)
    # Halfway between two orientations of one row: the mean of the two.
    a, b = t.index(2, 4), t.index(2, 5)
    theta, phi = np.radians(30.0), np.radians(4.5 * 30.0)
    n = [np.sin(theta) * np.cos(phi), np.sin(theta) * np.sin(phi), np.cos(theta)]
    assert t.interpolate_illuminance([n])[0] == pytest.approx(
        0.5 * (t.illuminance[a] + t.illuminance[b]), rel=1e-12
    )


def test_direct_plane_equals_table_at_grid_normals(dome):
    vals = np.repeat((500.0 + 800.0 * dome.vertices[:, 2:]) * np.ones(3), 1, 0)[None]
    t = pp.OrientationTable(dome, vals, [2e4], 0.2, stacks=3, slices=8)
    idx = [0, 13, 30, 47]
    direct = t.interpolate_plane(t.normals[idx], mode="direct")
    neigh = t.interpolate_plane(t.normals[idx], mode="neighbours")
    for k, o in enumerate(idx):
        assert np.allclose(direct[k], t.sector_luminance(o)[:, :, 1])
        assert np.allclose(neigh[k], t.sector_luminance(o)[:, :, 1])
    # Their sum gives the illuminance.
    e = np.pi * direct.sum(axis=1) / (t.rings * t.sectors)
    assert np.allclose(e, t.illuminance[idx])
    mask = np.zeros(t.rings * t.sectors, dtype=bool)
    assert t.illuminance_through(t.normals[13], mask) == pytest.approx(t.illuminance[13])
    mask[:] = True
    assert t.illuminance_through(t.normals[13], mask) == pytest.approx([0.0])


def test_with_sky_reuses_geometry(dome):
    t = pp.OrientationTable(dome, _uniform(dome, 1.0), [0.0, 0.0], 0.0, stacks=3, slices=8)
    t2 = t.with_sky(_uniform(dome, 2.0, hours=3), [0.0, 0.0, 0.0], 0.0)
    assert t2.hours == 3
    assert np.allclose(t2.illuminance, 2.0 * t.illuminance[:, :1])


def test_save_load_and_refuse_mismatch(dome, tmp_path):
    t = pp.OrientationTable(dome, _uniform(dome, 900.0), [3e4, 2e4], 0.2, stacks=2, slices=6)
    path = tmp_path / "table.ppot"
    t.save(path)
    back = pp.OrientationTable.load(path, expect=t)
    key = pp.OrientationTable.key_for(
        dome, _uniform(dome, 900.0), [3e4, 2e4], 0.2, stacks=2, slices=6
    )
    assert key == t.key
    assert pp.OrientationTable.load(path, expect=key).hours == 2
    assert np.array_equal(back.illuminance, t.illuminance)
    assert back.key == t.key
    other = pp.OrientationTable(dome, _uniform(dome, 901.0), [3e4, 2e4], 0.2, stacks=2, slices=6)
    with pytest.raises(pp.ParameterError, match="sky_hash"):
        pp.OrientationTable.load(path, expect=other)
    with pytest.raises(pp.ParameterError, match="stacks 2 in the file, 9 requested"):
        pp.OrientationTable.load(path, expect={**t.key, "stacks": 9})
    damaged = tmp_path / "damaged.ppot"
    data = path.read_bytes()
    damaged.write_bytes(data[:-8])
    with pytest.raises(pp.ParameterError, match="bytes"):
        pp.OrientationTable.load(damaged)


def test_a_damaged_file_is_refused_not_a_panic(dome, tmp_path):
    # stacks 2, slices 6: 3 * (1 + V + 30) per hour is even (V = 545), so a
    # header hours of 2 + 2^63 gave the same byte count as 2 modulo 2^64 and
    # the load panicked allocating 2^63 hours; a NaN among the stored
    # illuminances (which the rebuilt ones must equal) was not noticed.
    t = pp.OrientationTable(dome, _uniform(dome, 900.0), [3e4, 2e4], 0.2, stacks=2, slices=6)
    path = tmp_path / "table.ppot"
    t.save(path)
    header, data = path.read_bytes().split(b"\n", 1)
    damaged = tmp_path / "damaged.ppot"
    damaged.write_bytes(header.replace(b"hours=2", b"hours=%d" % (2 + 2**63)) + b"\n" + data)
    with pytest.raises(pp.ParameterError, match="hours"):
        pp.OrientationTable.load(damaged)
    damaged.write_bytes(header + b"\n" + data[:-8] + np.float64(np.nan).tobytes())
    with pytest.raises(pp.ParameterError, match="stored illuminances"):
        pp.OrientationTable.load(damaged)


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"stacks": 0}, "stacks"),
        ({"slices": 1000}, "slices"),
        ({"rings": 0}, "rings"),
        ({"albedo": 1.5}, "albedo"),
    ],
)
def test_bad_parameters(dome, kwargs, name):
    albedo = kwargs.pop("albedo", 0.2)
    with pytest.raises(pp.ParameterError, match=name):
        pp.OrientationTable(dome, _uniform(dome, 1.0), [0.0, 0.0], albedo, **kwargs)


def test_index_and_key_for_refuse_what_no_table_has(dome):
    # index(1.5, 2) returned 14.0 and index(True, 0) row 1; key_for gave a key
    # with rings 0 and stacks -5, which no table can match.
    t = pp.OrientationTable(dome, _uniform(dome, 1.0), [0.0, 0.0], 0.2, stacks=3, slices=8)
    assert t.index(np.int64(2), 1) == 17
    for i, j in [(1.5, 2), (True, 0), (1, 2.0)]:
        with pytest.raises(pp.ParameterError, match="must be an integer"):
            t.index(i, j)
    for kwargs, name in [
        ({"rings": 0}, "rings"),
        ({"stacks": -5}, "stacks"),
        ({"slices": 0}, "slices"),
        ({"sectors": 1.5}, "sectors"),
    ]:
        with pytest.raises(pp.ParameterError, match=name):
            pp.OrientationTable.key_for(dome, _uniform(dome, 1.0), [0.0, 0.0], **kwargs)


@pytest.mark.parametrize("scale", [1e-300, 1e-200, 1e200, 1e300])
def test_the_length_of_a_normal_does_not_matter(dome, scale):
    # Their squares underflow to 0 or overflow: such normals were refused
    # as "not a finite non-zero vector".
    vals = np.repeat((1000.0 + 4000.0 * np.clip(dome.vertices[:, :1], 0, None))[None], 1, 0)
    t = pp.OrientationTable(dome, np.repeat(vals, 3, axis=2), [3e4], 0.2, stacks=4, slices=8)
    n = np.array([[0.3, -0.5, 0.8], [-0.6, 0.2, -0.4], [1.0, 0.0, 0.0]])
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    e = t.interpolate_illuminance(n)
    assert np.allclose(t.interpolate_illuminance(n * scale), e, rtol=1e-12, atol=0)
    assert np.allclose(t.interpolate_plane(n * scale), t.interpolate_plane(n), rtol=1e-12)
    assert np.allclose(t.illuminance_through(n[0] * scale), t.illuminance_through(n[0]))
    with pytest.raises(pp.ParameterError, match="normals: row 1 is the zero vector"):
        t.interpolate_illuminance([[0.0, 0.0, 1.0], [0.0, 0.0, 0.0]])


def test_bad_arrays(dome):
    with pytest.raises(pp.ParameterError, match="vertex_xyz"):
        pp.OrientationTable(dome, np.ones((2, 5, 3)), [0.0, 0.0])
    with pytest.raises(pp.ParameterError, match="ground_illuminance"):
        pp.OrientationTable(dome, _uniform(dome, 1.0), [0.0, 0.0, 0.0])
    t = pp.OrientationTable(dome, _uniform(dome, 1.0), [0.0, 0.0], stacks=2, slices=4)
    with pytest.raises(pp.ParameterError, match="normals"):
        t.interpolate_illuminance([[0.0, 0.0, 0.0]])
    with pytest.raises(pp.ParameterError, match="mode"):
        t.interpolate_plane([[0.0, 0.0, 1.0]], mode="bogus")
    for bad in (-1, 5 * 4, 2.0):
        with pytest.raises(pp.ParameterError, match="index"):
            t.sector_luminance(bad)
        with pytest.raises(pp.ParameterError, match="index"):
            t.sector_samples(bad)


def _quadrature_horizontal(sky, n_mu, n_phi):
    """E = int_0^2pi int_0^1 L(mu, phi) mu dmu dphi: Gauss-Legendre in mu = cos(theta),
    periodic trapezoid in phi. Independent of the dome and of the polar plane."""
    x, w = np.polynomial.legendre.leggauss(n_mu)
    mu, wmu = 0.5 * (x + 1.0), 0.5 * w
    phi = (np.arange(n_phi) + 0.25) * 2 * np.pi / n_phi
    s = np.sqrt(1.0 - mu**2)
    d = np.stack(
        [
            s[:, None] * np.cos(phi)[None, :],
            s[:, None] * np.sin(phi)[None, :],
            np.broadcast_to(mu[:, None], (n_mu, n_phi)),
        ],
        axis=-1,
    )
    lum = sky.luminance(d.reshape(-1, 3)).reshape(n_mu, n_phi)
    return float(((lum * (mu * wmu)[:, None]).sum(axis=0)).sum() * 2 * np.pi / n_phi)


def test_upward_normal_under_preetham_matches_fine_quadrature():
    site = pp.Site(39.28583, -0.26917)
    hours = [7.0, 12.0, 17.0]
    skies = [pp.PreethamSky(s, 3.0) for s in pp.sun_position(site, 175, hours)]
    table = pp.OrientationTable.from_skies(skies, ground_illuminance=np.zeros((3, 3)))
    for k, sky in enumerate(skies):
        exact = _quadrature_horizontal(sky, 128, 512)
        # The quadrature itself has converged.
        assert _quadrature_horizontal(sky, 64, 256) == pytest.approx(exact, rel=2e-4)
        assert table.illuminance[0, k] == pytest.approx(exact, rel=5e-3)


def test_any_normal_against_a_quadrature_of_the_sphere():
    # E(n) = int L(w) max(0, n.w) dw over the whole sphere (the model's sky above,
    # the open ground of luminance albedo * E_h / pi below), by a 200 000-point
    # Fibonacci quadrature; against the table interpolated at random normals.
    from polarplane.orientation import horizontal_illuminance

    site = pp.Site(39.28583, -0.26917)
    sky = pp.PreethamSky(pp.sun_position(site, 175, 9.0), 3.0)
    table = pp.OrientationTable.from_skies([sky], albedo=0.2)
    n_q = 200_000
    i = np.arange(n_q) + 0.5
    z = 1.0 - 2.0 * i / n_q
    a = np.pi * (1.0 + 5**0.5) * i
    w = np.stack([np.sqrt(1 - z * z) * np.cos(a), np.sqrt(1 - z * z) * np.sin(a), z], axis=1)
    lum = np.full(n_q, 0.2 * horizontal_illuminance(sky)[1] / np.pi)
    lum[z > 0] = sky.luminance(w[z > 0])
    rng = np.random.default_rng(9)
    normals = rng.normal(size=(60, 3))
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    exact = 4 * np.pi / n_q * np.clip(normals @ w.T, 0.0, None) @ lum
    rel = np.abs(table.interpolate_illuminance(normals)[:, 0] / exact - 1.0)
    assert rel.mean() < 5e-3
    assert rel.max() < 3e-2


def test_interpolated_illuminance_against_directly_computed_planes():
    # The default grid (9 x 36) interpolated at random normals against each normal's
    # own plane computed directly (its 32 x 64 sector centres located in the dome),
    # under the default scene's calibrated sky at three hours. docs/orientation-table.md
    # reports mean 0.12 %, 95th percentile 0.35 % over 3000 normals and 14 hours.
    site = pp.Site(39.28583, -0.26917)
    skies = [
        pp.calibrate(pp.PreethamSky(s, 3.0), site)
        for s in pp.sun_position(site, 175, [8.0, 12.0, 17.0])
    ]
    table = pp.OrientationTable.from_skies(skies, albedo=0.2)
    assert (table.stacks, table.slices) == (9, 36)
    rng = np.random.default_rng(21)
    normals = rng.normal(size=(300, 3))
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    planes = table.interpolate_plane(normals, mode="direct")  # (L, n*m, H) [cd/m^2]
    direct = np.pi * planes.sum(axis=1) / (table.rings * table.sectors)  # [lux]
    rel = np.abs(table.interpolate_illuminance(normals) / direct - 1.0)
    assert rel.mean() < 3e-3
    assert np.percentile(rel, 95) < 1e-2
    assert rel.max() < 8e-2


def test_negative_sky_or_ground_light_is_refused_naming_where(dome):
    # A uniform sky of -5 cd/m^2 gave an upward illuminance of -5 pi lux and
    # a ground of -100 lux a negative reflected light: no light is negative.
    vals = _uniform(dome, 5.0)
    vals[1, 7, 2] = -1e-3
    with pytest.raises(
        pp.ParameterError,
        match=r"vertex_xyz: must be >= 0 \[cd/m\^2\], got -0.001 "
        r"at \(hour, vertex, channel\) = \(1, 7, 2\)",
    ):
        pp.OrientationTable(dome, vals, [0.0, 0.0], stacks=2, slices=4)
    with pytest.raises(
        pp.ParameterError,
        match=r"ground_illuminance: must be >= 0 \[lux\], got -100.0 "
        r"at \(hour, channel\) = \(1, 0\)",
    ):
        pp.OrientationTable(dome, _uniform(dome, 5.0), [0.0, -100.0], stacks=2, slices=4)
    t = pp.OrientationTable(dome, _uniform(dome, 5.0), [0.0, 0.0], stacks=2, slices=4)
    with pytest.raises(pp.ParameterError, match="vertex_xyz: must be >= 0"):
        t.with_sky(-_uniform(dome, 5.0), [0.0, 0.0])
    with pytest.raises(pp.ParameterError, match="ground_illuminance: must be >= 0"):
        t.with_sky(_uniform(dome, 5.0), [[0.0, 0.0, 0.0], [1.0, 1.0, -1.0]])
    # Zero stays allowed (a dark hour) and a uniform sky still gives pi L upwards.
    assert t.illuminance[0] == pytest.approx([5.0 * np.pi, 5.0 * np.pi], rel=1e-12)


@pytest.mark.parametrize(
    "mask", [[0.3] * 32, np.ones(32, dtype=np.uint8), ["False"] * 32, np.zeros(32, dtype=float)]
)
def test_illuminance_through_refuses_a_mask_that_is_not_booleans(dome, mask):
    # Cast to bool, a visible fraction 0.3 or the text "False" read as
    # occluded, and all the light went: a 1 x 32 plane's mask of 0.3s gave 0 lux.
    t = pp.OrientationTable(dome, _uniform(dome, 5.0), [0.0, 0.0], rings=1, sectors=32)
    with pytest.raises(pp.ParameterError, match=r"mask: must be booleans \(True = occluded\)"):
        t.illuminance_through([0.0, 0.0, 1.0], mask)
    # Booleans, as a list or an array, are taken: all open gives pi L.
    assert t.illuminance_through([0.0, 0.0, 1.0], [False] * 32) == pytest.approx([5 * np.pi] * 2)


def test_a_sky_with_minus_zero_is_the_sky_with_zero(dome, tmp_path):
    # The sky hash fed each value's bit pattern, so -0.0 (a luminance of
    # -0.0 * x, a ground of np.negative(0.0)) made another sky than 0.0: a
    # table saved for one was refused as "a different sky" for the other.
    plus, minus = _uniform(dome, 700.0), _uniform(dome, 700.0)
    plus[:, ::7] = 0.0
    minus[:, ::7] = -0.0
    assert np.signbit(minus).any() and not np.signbit(plus).any()
    grid = {"stacks": 2, "slices": 6}
    key = pp.OrientationTable.key_for(dome, plus, [0.0, 3e4], 0.0, **grid)
    assert pp.OrientationTable.key_for(dome, minus, [-0.0, 3e4], -0.0, **grid) == key
    # One bit more is another sky still.
    other = plus.copy()
    other[0, 1, 0] = np.nextafter(700.0, 800.0)
    assert pp.OrientationTable.key_for(dome, other, [0.0, 3e4], 0.0, **grid) != key
    table = pp.OrientationTable(dome, minus, [-0.0, 3e4], -0.0, **grid)
    assert table.key == key
    table.save(tmp_path / "t.ppot")
    back = pp.OrientationTable.load(tmp_path / "t.ppot", expect=key)
    assert back.key == key
    # NaN never reaches the hash: a sky with one is refused.
    plus[1, 3, 2] = np.nan
    with pytest.raises(pp.ParameterError, match="vertex_xyz: must be finite"):
        pp.OrientationTable.key_for(dome, plus, [0.0, 3e4], 0.0, **grid)
