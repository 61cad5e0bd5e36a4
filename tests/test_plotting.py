"""Figures: structural checks (bars equal the sector totals, thresholds marked, files written), no image baselines."""

from __future__ import annotations

import math

import numpy as np
import pytest
import xarray as xr

from titanflux import climatology as C
from titanflux import plotting as P
from titanflux.cli import main
from titanflux.environment import TITAN_RADIUS_M

HOUR = 3600.0


@pytest.fixture(scope="module")
def clim():
    """Climatology of a small designed flux field on a 6 x 8 grid."""
    rng = np.random.default_rng(11)
    nt = 48
    lat = np.linspace(-50.0, 50.0, 6)
    lon = np.arange(8) * 45.0
    az = np.radians(rng.uniform(0, 360, (nt, 6, 8)))
    q = rng.gamma(2.0, 1e-3, (nt, 6, 8)) * (1 + np.cos(np.radians(lat)))[None, :, None]
    e, n = q * np.sin(az) + 1e-3, q * np.cos(az)
    ds = xr.Dataset(
        {
            "mass_flux_east": (("time", "lat", "lon"), e),
            "mass_flux_north": (("time", "lat", "lon"), n),
            "u_star": (("time", "lat", "lon"), rng.uniform(0, 0.15, (nt, 6, 8))),
            "eta_q": (("time", "lat", "lon"), rng.uniform(0, 1, (nt, 6, 8))),
            "u_star_it": 0.03,
            "u_star_ft": 0.12,
        },
        coords={"time": ("time", np.arange(nt) * HOUR, {"units": "seconds since 2000-01-01"}), "lat": lat,
                "lon": lon},
    )  # fmt: skip
    return C.climatology(ds, points=[(10.0, 180.0)]).compute()


def _bars(ax):
    (container,) = ax.containers
    return np.array([b.get_height() for b in container]), np.array([b.get_x() + b.get_width() / 2 for b in container])


def test_rose_bars_equal_the_sector_totals(clim):
    stats = C.band_statistics(clim)
    totals = stats.sector_transport.isel(year=0)
    fig = P.plot_rose(totals, rdp=float(stats.resultant_drift_potential[0]),
                      rdd=float(stats.resultant_drift_direction[0]))  # fmt: skip
    ax = fig.axes[0]
    heights, theta = _bars(ax)
    np.testing.assert_array_equal(heights, totals.values)
    np.testing.assert_allclose(theta, np.radians(totals.sector.values))
    assert ax.get_theta_direction() == -1 and ax.get_theta_offset() == pytest.approx(math.pi / 2)
    (arrow,) = [a for a in ax.texts if hasattr(a, "xy") and a.arrow_patch is not None]
    assert arrow.xy == pytest.approx((math.radians(float(stats.resultant_drift_direction[0])),
                                      float(stats.resultant_drift_potential[0])))  # fmt: skip
    assert "kg m$^{-1}$ per Titan year" in ax.get_xlabel()


def test_rose_of_opposite_winds_has_no_arrow_and_rejects_bad_totals():
    totals = xr.DataArray([0.0, 0.0, 5.0, 0.0, 0.0, 0.0, 5.0, 0.0], dims="sector",
                          coords={"sector": np.arange(8) * 45.0})  # fmt: skip
    fig = P.plot_rose(totals, rdp=0.0, rdd=float("nan"))
    heights, _ = _bars(fig.axes[0])
    np.testing.assert_array_equal(heights, totals.values)
    assert not [a for a in fig.axes[0].texts if getattr(a, "arrow_patch", None) is not None]
    with pytest.raises(ValueError, match="sector_totals"):
        P.plot_rose([1.0, -1.0])
    with pytest.raises(ValueError, match="sector"):
        P.plot_rose(xr.DataArray(np.ones((2, 2)), dims=("year", "sector")))


def test_grid_of_roses_draws_each_point(clim):
    points = [(10.0, 180.0), (-50.0, 0.0), (30.0, 90.0)]
    fig = P.plot_roses(clim, points, ncols=2)
    polar = [ax for ax in fig.axes if ax.name == "polar"]
    assert len(polar) == 3
    for ax, (lat, lon) in zip(polar, points):
        heights, _ = _bars(ax)
        np.testing.assert_array_equal(heights, C.point_statistics(clim, lat, lon).sector_transport[0].values)


@pytest.mark.parametrize("projection", ["platecarree", "robinson"])
def test_titan_map_has_globe_shading_arrows_and_insets(clim, projection):
    from cartopy.mpl.feature_artist import FeatureArtist
    from matplotlib.collections import QuadMesh
    from matplotlib.quiver import Quiver

    fig = P.plot_map(clim, projection=projection, rose_points=[(10.0, 180.0)])
    ax = fig.axes[0]
    assert ax.projection.globe.semimajor_axis == TITAN_RADIUS_M
    assert ax.projection.globe.semiminor_axis == TITAN_RADIUS_M
    children = ax.get_children()
    assert any(isinstance(c, Quiver) for c in children)
    assert any(isinstance(c, QuadMesh) for c in children)
    assert not any(isinstance(c, FeatureArtist) for c in children)  # no coastlines or other features
    cbar_axes = [a for a in fig.axes if "kg m$^{-1}$" in a.get_xlabel()]
    assert cbar_axes, "colour bar with units"
    insets = [c for c in children if getattr(c, "name", "") == "polar"]
    assert len(insets) == 1
    heights, _ = _bars(insets[0])
    np.testing.assert_array_equal(heights, C.point_statistics(clim, 10.0, 180.0).sector_transport[0].values)


def test_ustar_histograms_mark_thresholds_and_print_the_fraction():
    # point: 4 of 10 samples between 0.03 and 0.12; band: 2 locations, 3 of 20 between
    up = np.array([0.01, 0.02, 0.03, 0.05, 0.08, 0.12, 0.2, 0.3, 0.01, 0.15])
    ub = np.stack([np.full(10, 0.01), np.r_[0.05, 0.06, 0.07, np.full(7, 0.2)]], axis=1)
    fig = P.plot_ustar_histograms(up, ub, u_star_it=0.03, u_star_ft=0.12)
    ax = fig.axes[0]
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert any("40.0 %" in t for t in labels) and any("15.0 %" in t for t in labels)
    vlines = sorted(line.get_xdata()[0] for line in ax.get_lines())
    assert vlines == [0.03, 0.12]
    assert "m s$^{-1}$" in ax.get_xlabel() and "%" in ax.get_ylabel()
    # bar areas: the histogram of the point sums to 100 % of the time
    patches = [p for p in ax.patches if p.get_label() and "40.0 %" in p.get_label()]
    assert patches
    w = np.array([1, 1, 1, 1, 2, 2, 2, 2, 1, 1], float)
    assert P.between_fraction(up, 0.03, 0.12, w) == pytest.approx(6 / 14)
    with pytest.raises(ValueError, match="thresholds"):
        P.plot_ustar_histograms(up, ub, u_star_it=0.2, u_star_ft=0.1)


def test_savefig_writes_png_and_pdf_atomically(tmp_path):
    fig = P.plot_rose([1.0, 2.0, 3.0, 4.0])
    written = P.savefig(fig, tmp_path / "rose.png", pdf=True)
    assert [p.name for p in written] == ["rose.png", "rose.pdf"]
    assert (tmp_path / "rose.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert (tmp_path / "rose.pdf").read_bytes()[:4] == b"%PDF"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["rose.pdf", "rose.png"]
    with pytest.raises(ValueError, match="png or .pdf"):
        P.savefig(fig, tmp_path / "rose.jpg")


def test_plot_cli_makes_every_figure(tmp_path, clim):
    nt = 12
    lat, lon = np.array([-20.0, 0.0, 20.0]), np.array([0.0, 90.0, 180.0, 270.0])
    u = np.linspace(0.0, 0.2, nt * 12).reshape(nt, 3, 4)
    flux = xr.Dataset(
        {name: (("time", "lat", "lon"), np.zeros((nt, 3, 4))) for name in C.FLUX_VARIABLES},
        coords={"time": ("time", np.arange(nt) * HOUR, {"units": "seconds since 2000-01-01"}), "lat": lat,
                "lon": lon},
    )  # fmt: skip
    flux["u_star"] = (("time", "lat", "lon"), u)
    flux["u_star_it"], flux["u_star_ft"] = 0.03, 0.12
    flux_path, clim_path = tmp_path / "flux.nc", tmp_path / "clim.nc"
    flux.to_netcdf(flux_path)
    C.write_climatology(clim, clim_path)
    runs = {
        "rose.png": ["rose", str(clim_path), "--point", "10", "180", "--pdf"],
        "rose_band.png": ["rose", str(clim_path)],
        "roses.png": ["roses", str(clim_path), "--point", "0", "0", "--point", "10", "180"],
        "map.png": ["map", str(clim_path), "--rose-at", "10", "180", "--projection", "robinson"],
        "s5.png": ["ustar-hist", str(flux_path)],
    }
    for name, argv in runs.items():
        assert main(["plot", argv[0], *argv[1:], "-o", str(tmp_path / name)]) == 0, name
        assert (tmp_path / name).stat().st_size > 10_000
    assert (tmp_path / "rose.pdf").exists()
    assert main(["plot", "rose", str(tmp_path / "missing.nc"), "-o", str(tmp_path / "x.png")]) == 2


def test_standard_figures_for_the_demo(tmp_path, clim):
    written = P.write_standard_figures(clim, tmp_path, prefix="demo_")
    assert sorted(p.name for p in written) == ["demo_map.png", "demo_rose_equatorial_band.png", "demo_roses.png"]
    assert all(p.stat().st_size > 10_000 for p in written)
