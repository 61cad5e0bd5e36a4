"""Figures: drift roses, Titan maps of the yearly transport, and the u* histograms of the supplement's Figure S5.

Every function draws from precomputed numbers (the climatology of :mod:`titanflux.climatology`) and returns a
:class:`matplotlib.figure.Figure` made without pyplot (no global figure state, any backend; saving uses Agg);
:func:`savefig` writes PNG (and PDF on request) atomically. Nothing here
computes physics except what a figure prints (the time fraction between the thresholds, with the rule of the
climatology).

* Drift roses are polar bar charts with theta zero at north, clockwise: one bar per direction sector, its height
  exactly the sector total (kg m-1 per Titan year), bars pointing where the sand goes (or where the wind comes
  from, with the ``"from"`` convention of the climatology). The resultant drift (RDP, RDD) is drawn as an arrow
  on the same radial scale as the bars.
* Titan maps use cartopy with a spherical Titan globe (radius :data:`titanflux.environment.TITAN_RADIUS_M`),
  never coastlines, stock images or tiles (nothing is downloaded): magnitude shading, the yearly vector
  transport as arrows (Figure S7), labelled gridlines, optional inset roses.
* Figure S5: time-weighted histograms of u* at the anti-Saturnian point and over 23 equatorial locations, with
  the impact and fluid thresholds marked and the fraction of the time between them printed.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import xarray as xr
from matplotlib.colors import LogNorm, Normalize
from matplotlib.figure import Figure
from matplotlib.ticker import FuncFormatter, MaxNLocator

from titanflux.climatology import (
    ANTI_SATURNIAN_POINT,
    EQUATORIAL_BAND,
    band_statistics,
    equatorial_locations,
    point_statistics,
    ustar_samples,
)
from titanflux.environment import TITAN_RADIUS_M

__all__ = [
    "TRANSPORT_UNITS_LABEL",
    "titan_globe",
    "titan_projection",
    "plot_rose",
    "plot_rose_statistics",
    "plot_roses",
    "plot_map",
    "between_fraction",
    "plot_ustar_histograms",
    "savefig",
    "write_standard_figures",
]

#: Axis label of yearly transport [kg m-1 per Titan year].
TRANSPORT_UNITS_LABEL = "kg m$^{-1}$ per Titan year"
_COMPASS = ("N", "NE", "E", "SE", "S", "SW", "W", "NW")
_ROSE_COLOR = "#c8782a"
_ARROW_COLOR = "#1f3a93"


def _sig(value: float, digits: int = 3) -> str:
    """Compact number: 3 significant digits, mathtext powers of ten outside 1e-3..1e4."""
    if value == 0 or not np.isfinite(value):
        return "0" if value == 0 else "-"
    if 1e-3 <= abs(value) < 1e4:
        return f"{value:.0f}" if abs(value) >= 10**digits else f"{value:.{digits}g}"
    mant, exp = f"{value:.{digits - 1}e}".split("e")
    return f"{mant}$\\times$10$^{{{int(exp)}}}$"


def _latlon(lat: float, lon: float) -> str:
    ns = "N" if lat >= 0 else "S"
    return f"{abs(lat):.1f}$^\\circ${ns}, {lon % 360:.1f}$^\\circ$E"


def _lat_band(lat0: float, lat1: float) -> str:
    def one(v):
        return f"{abs(v):g}$^\\circ${'N' if v > 0 else 'S' if v < 0 else ''}"

    return f"{one(lat0)}$-${one(lat1)}"


# --------------------------------------------------------------------------------------------- roses


def _check_totals(sector_totals) -> tuple[np.ndarray, np.ndarray, str]:
    if isinstance(sector_totals, xr.DataArray):
        if sector_totals.dims != ("sector",):
            raise ValueError(f"sector_totals must be 1-D along 'sector', got dims {sector_totals.dims}")
        values = np.asarray(sector_totals.values, dtype=np.float64)
        centres = np.asarray(sector_totals["sector"].values, dtype=np.float64) if "sector" in sector_totals.coords \
            else np.arange(values.size) * 360.0 / values.size  # fmt: skip
        convention = sector_totals["sector"].attrs.get("direction_convention", "to") \
            if "sector" in sector_totals.coords else "to"  # fmt: skip
    else:
        values = np.asarray(sector_totals, dtype=np.float64)
        if values.ndim != 1:
            raise ValueError(f"sector_totals must be 1-D, got shape {values.shape}")
        centres = np.arange(values.size) * 360.0 / max(values.size, 1)
        convention = "to"
    if values.size == 0:
        raise ValueError("sector_totals is empty")
    if not np.all(np.isfinite(values)) or np.any(values < 0):
        raise ValueError("sector_totals must be finite and >= 0")
    return values, centres, convention


def _setup_polar(ax) -> None:
    ax.set_theta_zero_location("N")
    ax.set_theta_direction(-1)
    ax.set_thetagrids(np.arange(0, 360, 45), _COMPASS)


def plot_rose(
    sector_totals,
    *,
    rdp: float | None = None,
    rdd: float | None = None,
    ax=None,
    title: str | None = None,
    color: str = _ROSE_COLOR,
    units: str = TRANSPORT_UNITS_LABEL,
    annotate: bool = True,
) -> Figure:
    """Drift rose drawn from sector totals: bar heights equal the totals.

    Parameters
    ----------
    sector_totals : xarray.DataArray or array_like
        1-D along ``sector`` (coordinate: centre azimuths [degrees clockwise from north]; its
        ``direction_convention`` attribute names the convention), e.g. ``sector_transport`` of a point or region
        of the climatology [kg m-1 per Titan year]. A plain array is taken as sectors centred on k 360/n.
    rdp, rdd : float, optional
        Resultant drift potential (same units as the totals) and direction [degrees, "to"]; drawn as an arrow on
        the bars' radial scale when both are given and RDP > 0.
    ax : matplotlib polar Axes, optional
        Axes to draw into (a new figure otherwise).
    title : str, optional
        Axes title.
    color : str
        Bar colour.
    units : str
        Units of the radial axis.
    annotate : bool
        Print DP, RDP, RDD and RDP/DP under the rose and the units.

    Returns
    -------
    matplotlib.figure.Figure
        The figure; ``ax.containers[0]`` is the bar container, one bar per sector.
    """
    values, centres, convention = _check_totals(sector_totals)
    n = values.size
    if ax is None:
        fig = Figure(figsize=(5.2, 5.6), layout="constrained")
        ax = fig.add_subplot(projection="polar")
    fig = ax.figure
    if getattr(ax, "name", "") != "polar":
        raise ValueError("ax must be a polar Axes (projection='polar')")
    _setup_polar(ax)
    width = 2.0 * math.pi / n
    bars = ax.bar(np.radians(centres), values, width=width * 0.92, bottom=0.0, color=color,
                  edgecolor="0.25", linewidth=0.5, align="center", label="sector totals", zorder=2)  # fmt: skip
    dp = float(values.sum())
    rmax = float(values.max())
    have_arrow = rdp is not None and rdd is not None and np.isfinite(rdp) and np.isfinite(rdd) and rdp > 0
    if have_arrow:
        rmax = max(rmax, float(rdp))
        ax.annotate(
            "", xy=(math.radians(rdd), rdp), xytext=(0.0, 0.0),
            arrowprops={"arrowstyle": "-|>,head_length=0.6,head_width=0.3", "color": _ARROW_COLOR, "lw": 2.2},
            zorder=3,
        )  # fmt: skip
    ax.set_ylim(0.0, rmax * 1.08 if rmax > 0 else 1.0)
    exp = int(math.floor(math.log10(rmax))) if rmax > 0 else 0
    exp = 0 if -3 < exp < 4 else exp
    factor = 10.0**exp
    ax.yaxis.set_major_locator(MaxNLocator(4))
    ax.yaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v / factor:g}" if v > 0 else ""))
    ax.set_rlabel_position(float(centres[int(np.argmin(values))]) if n > 1 else 112.5)
    ax.tick_params(axis="y", labelsize=7, colors="0.3")
    ax.grid(True, lw=0.5, alpha=0.6)
    if title:
        ax.set_title(title, fontsize=10, pad=12)
    if annotate:
        sense = "bars: where the sand goes" if convention == "to" else "bars: where the wind comes from"
        if have_arrow:
            sense += "; arrow: resultant, same scale"
        scale = f"10$^{{{exp}}}$ {units}" if exp else units
        lines = [f"radial axis: {scale}", sense, f"DP = {_sig(dp)}"]
        if rdp is not None and rdd is not None and np.isfinite(rdp):
            ratio = rdp / dp if dp > 0 else float("nan")
            rdd_txt = f"{rdd:.0f}$^\\circ$" if np.isfinite(rdd) else "-"
            lines[-1] += f", RDP = {_sig(rdp)}"
            lines.append(f"RDD = {rdd_txt}, RDP/DP = {ratio:.2f}")
        ax.set_xlabel("\n".join(lines), fontsize=8, labelpad=8)
    bars.set_label("sector totals")
    return fig


def _sector_of(stats: xr.Dataset, year) -> tuple[xr.DataArray, float, float]:
    if "sector_transport" not in stats:
        raise KeyError("statistics lack 'sector_transport' (use point_statistics/region_statistics)")
    sel = stats if "year" not in stats.dims else stats.isel(year=_year_position(stats, year))
    totals = sel["sector_transport"].load()
    return totals, float(sel["resultant_drift_potential"]), float(sel["resultant_drift_direction"])


def _year_position(ds: xr.Dataset, year) -> int:
    years = list(np.asarray(ds["year"].values).tolist())
    if year is None:
        return 0
    if year not in years:
        raise ValueError(f"year {year!r} not in the climatology (years {years})")
    return years.index(year)


def plot_rose_statistics(
    stats: xr.Dataset, *, year: int | None = None, ax=None, title: str | None = None, note_partial: bool = True
) -> Figure:
    """Drift rose of a point or region summary (:func:`titanflux.climatology.point_statistics` etc.).

    Parameters
    ----------
    stats : xarray.Dataset
        With ``sector_transport`` (year, sector), ``resultant_drift_potential`` and
        ``resultant_drift_direction``.
    year : int, optional
        Titan year number (default: the first).
    ax : polar Axes, optional
        Axes to draw into.
    title : str, optional
        Title; default from ``stats.attrs["region"]``.
    note_partial : bool
        Say in the title when the Titan year is only partly covered.

    Returns
    -------
    matplotlib.figure.Figure
    """
    totals, rdp, rdd = _sector_of(stats, year)
    if title is None:
        title = f"Drift rose, {stats.attrs.get('region', '')}".rstrip(", ")
    note = _partial_note(stats, year) if note_partial else ""
    return plot_rose(totals, rdp=rdp, rdd=rdd, ax=ax, title=title + note)


def _partial_note(ds: xr.Dataset, year) -> str:
    """" (partial year: X % covered)" when the climatology's year is incomplete, else ""."""
    if "year_coverage" not in ds:
        return ""
    cov = float(ds["year_coverage"].isel(year=_year_position(ds, year)))
    return f"\n(partial Titan year: {100 * cov:.1f} % covered)" if cov < 0.999 else ""


def plot_roses(
    clim: xr.Dataset,
    points: Sequence[tuple[float, float]],
    *,
    year: int | None = None,
    ncols: int | None = None,
    titles: Sequence[str] | None = None,
) -> Figure:
    """A grid of drift roses at the grid cells nearest to some points.

    Parameters
    ----------
    clim : xarray.Dataset
        Climatology (:func:`titanflux.climatology.climatology` or its file).
    points : sequence of (lat, lon)
        Degrees north and east.
    year : int, optional
        Titan year number (default: the first).
    ncols : int, optional
        Columns of the grid (default: up to 4).
    titles : sequence of str, optional
        One per point.

    Returns
    -------
    matplotlib.figure.Figure
        One polar Axes per point, in order.
    """
    points = list(points)
    if not points:
        raise ValueError("points must name at least one (lat, lon)")
    if titles is not None and len(titles) != len(points):
        raise ValueError(f"titles has {len(titles)} entries for {len(points)} points")
    ncols = ncols or min(4, len(points))
    if ncols < 1:
        raise ValueError(f"ncols must be >= 1, got {ncols}")
    nrows = math.ceil(len(points) / ncols)
    fig = Figure(figsize=(3.6 * ncols, 3.9 * nrows + 0.6), layout="constrained")
    for k, (lat, lon) in enumerate(points):
        ax = fig.add_subplot(nrows, ncols, k + 1, projection="polar")
        stats = point_statistics(clim, lat, lon)
        clat, clon = stats.attrs["cell"]
        title = titles[k] if titles is not None else _latlon(clat, clon)
        plot_rose_statistics(stats, year=year, ax=ax, title=title, note_partial=False)
    note = _partial_note(clim, year).replace("\n", " ")
    fig.suptitle(f"Drift roses (bars: transported mass per sector, {TRANSPORT_UNITS_LABEL}){note}", fontsize=11)
    return fig


# --------------------------------------------------------------------------------------------- maps


def titan_globe():
    """Cartopy globe of Titan: a sphere of radius :data:`~titanflux.environment.TITAN_RADIUS_M` (no Earth ellipse)."""
    import cartopy.crs as ccrs  # noqa: PLC0415

    return ccrs.Globe(semimajor_axis=TITAN_RADIUS_M, semiminor_axis=TITAN_RADIUS_M, ellipse=None)


def titan_projection(name: str = "platecarree", *, central_longitude: float = 180.0):
    """A cartopy projection on the Titan globe.

    Parameters
    ----------
    name : {"platecarree", "robinson"}
        Projection.
    central_longitude : float
        Map centre [degrees_east]; 180 (the anti-Saturnian meridian) by default.

    Returns
    -------
    cartopy.crs.Projection
    """
    import cartopy.crs as ccrs  # noqa: PLC0415

    key = str(name).lower().replace("_", "").replace(" ", "")
    if key == "platecarree":
        return ccrs.PlateCarree(central_longitude=central_longitude, globe=titan_globe())
    if key == "robinson":
        return ccrs.Robinson(central_longitude=central_longitude, globe=titan_globe())
    raise ValueError(f"projection must be 'platecarree' or 'robinson', got {name!r}")


def _edges_1d(c: np.ndarray, clip=None) -> np.ndarray:
    if c.size == 1:
        return np.array([c[0] - 0.5, c[0] + 0.5])
    mid = 0.5 * (c[1:] + c[:-1])
    e = np.concatenate([[2 * c[0] - mid[0]], mid, [2 * c[-1] - mid[-1]]])
    return np.clip(e, *clip) if clip else e


def plot_map(
    clim: xr.Dataset,
    *,
    year: int | None = None,
    projection: str = "platecarree",
    shade: str = "resultant",
    log: bool | None = None,
    stride: int | None = None,
    rose_points: Sequence[tuple[float, float]] = (),
    rose_size: float = 0.085,
    title: str | None = None,
    cmap: str = "YlOrBr",
    min_arrow: float = 0.05,
) -> Figure:
    """Titan map of the yearly transport (the supplement's Figure S7): shading, arrows, optional inset roses.

    Parameters
    ----------
    clim : xarray.Dataset
        Climatology with ``transport_east``, ``transport_north`` (year, lat, lon) [kg m-1 per Titan year].
    year : int, optional
        Titan year number (default: the first).
    projection : {"platecarree", "robinson"}
        Map projection on the Titan sphere, centred on 180 E.
    shade : {"resultant", "drift_potential", "none"}
        Shading: the magnitude of the yearly vector transport (RDP), the total transported mass (DP), or none.
    log : bool, optional
        Logarithmic colour scale; default: when the shaded field spans more than two decades.
    stride : int, optional
        Draw every ``stride``-th arrow in each direction (default: at most about 48 arrows across).
    rose_points : sequence of (lat, lon)
        Inset drift roses at these points (nearest cells).
    rose_size : float
        Inset rose size as a fraction of the map width.
    title : str, optional
        Title.
    cmap : str
        Colour map of the shading.
    min_arrow : float
        Arrows shorter than this fraction of the 95th-percentile arrow are not drawn (the shading shows them).

    Returns
    -------
    matplotlib.figure.Figure
        The map axes is ``fig.axes[0]`` (a cartopy GeoAxes); inset roses are polar child axes of it.
    """
    import cartopy.crs as ccrs  # noqa: PLC0415

    for name in ("transport_east", "transport_north"):
        if name not in clim:
            raise KeyError(f"the climatology lacks {name!r}")
    if shade not in ("resultant", "drift_potential", "none"):
        raise ValueError(f"shade must be 'resultant', 'drift_potential' or 'none', got {shade!r}")
    k = _year_position(clim, year)
    east = np.asarray(clim["transport_east"].isel(year=k).transpose("lat", "lon").values, dtype=float)
    north = np.asarray(clim["transport_north"].isel(year=k).transpose("lat", "lon").values, dtype=float)
    lat = np.asarray(clim["lat"].values, dtype=float)
    lon = np.asarray(clim["lon"].values, dtype=float)
    data_crs = ccrs.PlateCarree(globe=titan_globe())
    proj = titan_projection(projection)

    fig = Figure(figsize=(11.0, 6.4), layout="constrained")
    ax = fig.add_subplot(1, 1, 1, projection=proj)
    ax.set_global()

    if shade != "none":
        field = np.hypot(east, north) if shade == "resultant" else np.asarray(
            clim["drift_potential"].isel(year=k).transpose("lat", "lon").values, dtype=float)  # fmt: skip
        positive = field[np.isfinite(field) & (field > 0)]
        if log is None:
            log = positive.size > 0 and positive.max() / max(np.percentile(positive, 5), 1e-300) > 100
        if log and positive.size:
            vmax = float(positive.max())
            norm = LogNorm(vmin=max(float(np.percentile(positive, 5)), vmax * 1e-4), vmax=vmax)
            field = np.where(field > 0, field, np.nan)
        else:
            norm = Normalize(vmin=0.0, vmax=float(np.nanmax(field)) if np.any(np.isfinite(field)) else 1.0)
        mesh = ax.pcolormesh(_edges_1d(lon), _edges_1d(lat, (-90, 90)), field, transform=data_crs,
                             cmap=cmap, norm=norm, shading="flat", zorder=1)  # fmt: skip
        label = "|yearly vector transport| (RDP)" if shade == "resultant" else "transported mass (DP)"
        fig.colorbar(mesh, ax=ax, orientation="horizontal", shrink=0.6, pad=0.02, aspect=40,
                     label=f"{label}, {TRANSPORT_UNITS_LABEL}")  # fmt: skip

    if stride is None:
        stride = max(1, math.ceil(lon.size / 48))
    if stride < 1:
        raise ValueError(f"stride must be >= 1, got {stride}")
    ls, os_ = slice(None, None, stride), slice(None, None, stride)
    lon2, lat2 = np.meshgrid(lon[os_], lat[ls])
    ue, vn = east[ls, os_], north[ls, os_]
    mag = np.hypot(ue, vn)
    ok = np.isfinite(mag) & (mag > 0)
    if ok.any():
        ref = float(np.percentile(mag[ok], 95))
        ok &= mag >= min_arrow * ref  # arrows shorter than this would be dots
        spacing = 360.0 / max(lon.size / stride, 1)  # degrees between arrows
        # an arrow of the 95th-percentile length spans 1.1 arrow spacings
        scale = ref / (1.1 * spacing / 360.0)  # data units per map width ('width' scale units)
        q = ax.quiver(lon2[ok], lat2[ok], ue[ok], vn[ok], transform=data_crs, color="0.1", scale=scale,
                      scale_units="width", width=0.0018, headwidth=4.0, headlength=4.5, minlength=0.5,
                      zorder=3)  # fmt: skip
        key = float(f"{ref:.1g}")
        ax.quiverkey(q, 0.97, 1.03, key, f"{_sig(key, 1)} {TRANSPORT_UNITS_LABEL}", labelpos="W",
                     coordinates="axes", fontproperties={"size": 8})  # fmt: skip

    gl = ax.gridlines(draw_labels=True, linewidth=0.4, color="0.4", alpha=0.6, linestyle="--",
                      xlocs=np.arange(-180, 181, 60), ylocs=np.arange(-90, 91, 30))  # fmt: skip
    gl.top_labels = False
    gl.right_labels = False
    gl.xformatter = FuncFormatter(lambda v, _: f"{v % 360:.0f}$^\\circ$E")
    gl.yformatter = FuncFormatter(lambda v, _: f"{abs(v):.0f}$^\\circ${'N' if v > 0 else 'S' if v < 0 else ''}")
    gl.xlabel_style = gl.ylabel_style = {"size": 8}

    if rose_points:
        fig.canvas.draw()  # fix the map extent before placing the insets
        for plat, plon in rose_points:
            stats = point_statistics(clim, plat, plon)
            x, y = proj.transform_point(plon, plat, data_crs)
            fx, fy = ax.transAxes.inverted().transform(ax.transData.transform((x, y)))
            aspect = ax.bbox.width / ax.bbox.height
            w, h = rose_size, rose_size * aspect
            ins = ax.inset_axes([fx - w / 2, fy - h / 2, w, h], projection="polar", zorder=5)
            totals, rdp, rdd = _sector_of(stats, year)
            plot_rose(totals, rdp=rdp, rdd=rdd, ax=ins, annotate=False)
            ins.set_facecolor((1, 1, 1, 0.88))
            ins.set_xticklabels([])
            ins.set_yticklabels([])
            ins.grid(True, lw=0.3)
    yr = int(clim["year"].values[k])
    note = _partial_note(clim, year).replace("\n", " ")
    ax.set_title(title or f"Yearly saltation mass transport, Titan year {yr}{note} (arrows: where the sand goes)",
                 fontsize=11, loc="left")  # fmt: skip
    return fig


# --------------------------------------------------------------------------------------------- Figure S5


def between_fraction(u_star, u_star_it: float, u_star_ft: float, weights=None) -> float:
    """Time fraction with ``u*it <= u* <= u*ft`` (the climatology's rule), NaN samples left out.

    Parameters
    ----------
    u_star : array_like
        Friction velocities [m s-1], time along axis 0 (other axes are pooled).
    u_star_it, u_star_ft : float
        Thresholds [m s-1].
    weights : array_like, optional
        Sample durations [s] along axis 0 (or of the shape of ``u_star``); None: equal.

    Returns
    -------
    float
        Fraction in [0, 1].
    """
    u = np.asarray(u_star, dtype=np.float64)
    w = _hist_weights(u, weights)
    ok = np.isfinite(u)
    total = float(w[ok].sum())
    if not total > 0:
        raise ValueError("u_star has no valid samples")
    return float(w[ok & (u >= u_star_it) & (u <= u_star_ft)].sum() / total)


def _hist_weights(u: np.ndarray, weights) -> np.ndarray:
    if weights is None:
        return np.ones_like(u)
    w = np.asarray(weights, dtype=np.float64)
    if w.ndim == 1 and u.ndim > 1:
        w = w.reshape((-1,) + (1,) * (u.ndim - 1))
    try:
        w = np.broadcast_to(w, u.shape)
    except ValueError as exc:
        raise ValueError(f"weights of shape {np.shape(weights)} do not match u_star of shape {u.shape}") from exc
    if np.any(~np.isfinite(w)) or np.any(w < 0):
        raise ValueError("weights must be finite and >= 0")
    return w


def plot_ustar_histograms(
    u_point,
    u_band,
    *,
    u_star_it: float,
    u_star_ft: float,
    weights_point=None,
    weights_band=None,
    bins=None,
    point_label: str = "anti-Saturnian point (0$^\\circ$, 180$^\\circ$E)",
    band_label: str | None = None,
    title: str | None = None,
) -> Figure:
    """Figure S5: time-weighted histograms of u* at a point (red) and pooled over equatorial locations (blue).

    Parameters
    ----------
    u_point : array_like
        u* series at the point [m s-1].
    u_band : array_like
        u* series at the band locations, shape (time, n_locations) (or flat) [m s-1].
    u_star_it, u_star_ft : float
        Impact and fluid thresholds [m s-1], marked by vertical lines.
    weights_point, weights_band : array_like, optional
        Sample durations [s] (along time); None: equal.
    bins : int or array_like, optional
        Histogram bins [m s-1]; default 60 bins from 0 to max(1.5 u*ft, the largest u*).
    point_label, band_label : str
        Legend entries.
    title : str, optional
        Title.

    Returns
    -------
    matplotlib.figure.Figure
        Bars show the percentage of the time per bin; the legend prints the time fraction between the thresholds.
    """
    if not (np.isfinite(u_star_it) and np.isfinite(u_star_ft) and 0 < u_star_it <= u_star_ft):
        raise ValueError(f"thresholds must satisfy 0 < u_star_it <= u_star_ft, got {u_star_it}, {u_star_ft}")
    up = np.asarray(u_point, dtype=np.float64)
    ub = np.asarray(u_band, dtype=np.float64)
    wp = _hist_weights(up, weights_point)
    wb = _hist_weights(ub, weights_band)
    n_loc = ub.shape[1] if ub.ndim == 2 else 1
    band_label = band_label or f"{n_loc} equatorial locations ({_lat_band(*EQUATORIAL_BAND)})"
    fp = between_fraction(up, u_star_it, u_star_ft, wp)
    fb = between_fraction(ub, u_star_it, u_star_ft, wb)
    if bins is None:
        pooled = np.concatenate([up[np.isfinite(up)].ravel(), ub[np.isfinite(ub)].ravel()])
        top = max(1.5 * u_star_ft, float(np.percentile(pooled, 99.5)) if pooled.size else 0.0)
        bins = np.linspace(0.0, top, 61)
    bins = np.asarray(bins, dtype=np.float64) if np.ndim(bins) else bins
    overflow = np.ndim(bins) and (np.nanmax(up) > bins[-1] or np.nanmax(ub) > bins[-1])

    fig = Figure(figsize=(7.0, 4.4), layout="constrained")
    ax = fig.add_subplot()
    for u, w, color, label, frac in ((ub, wb, "#2b6cb0", band_label, fb), (up, wp, "#c53030", point_label, fp)):
        ok = np.isfinite(u)
        pct = 100.0 * w[ok] / w[ok].sum()
        values = np.minimum(u[ok], bins[-1]) if overflow else u[ok]  # the last bin holds the tail
        ax.hist(values.ravel(), bins=bins, weights=pct.ravel(), histtype="stepfilled", alpha=0.45, color=color,
                edgecolor=color, linewidth=1.2,
                label=f"{label}: {100 * frac:.1f} % of the time between the thresholds")  # fmt: skip
    ymax = ax.get_ylim()[1] * 1.15
    ax.set_ylim(0.0, ymax)
    for value, name, sub in ((u_star_it, "impact", "it"), (u_star_ft, "fluid", "ft")):
        ax.axvline(value, color="0.15", ls="--", lw=1.1, label="_threshold")
        ax.text(value, ymax * 0.98, f" $u_{{*,\\mathrm{{{sub}}}}}$ = {value:g} m s$^{{-1}}$\n ({name} threshold)",
                ha="left", va="top", fontsize=8)  # fmt: skip
    tail = f" (last bin: $u_*$ $\\geq$ {bins[-2]:.3g})" if overflow else ""
    ax.set_xlabel(f"friction velocity $u_*$ (m s$^{{-1}}$){tail}")
    ax.set_ylabel("time per bin (% of the record)")
    ax.set_xlim(bins[0] if np.ndim(bins) else 0.0, bins[-1] if np.ndim(bins) else None)
    ax.legend(loc="upper center", fontsize=8, frameon=False, bbox_to_anchor=(0.5, -0.14), ncols=1)
    ax.set_title(title or "Frequency distribution of $u_*$ (Figure S5)", fontsize=11)
    return fig


# --------------------------------------------------------------------------------------------- output


def savefig(fig: Figure, path: str | os.PathLike, *, pdf: bool = False, dpi: int = 200) -> list[Path]:
    """Save a figure as PNG (and PDF) atomically: temporary file in the same folder, then rename.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        Figure to save.
    path : str or path-like
        Destination, ``.png`` or ``.pdf`` (no suffix: ``.png`` is added).
    pdf : bool
        Also write the PDF next to the PNG (same stem).
    dpi : int
        Resolution of the PNG.

    Returns
    -------
    list of pathlib.Path
        Written files.
    """
    path = Path(path)
    if path.suffix == "":
        path = path.with_suffix(".png")
    if path.suffix.lower() not in (".png", ".pdf"):
        raise ValueError(f"figure path must end in .png or .pdf, got {path}")
    if not path.parent.exists():
        raise FileNotFoundError(f"output folder does not exist: {path.parent}")
    targets = [path]
    if pdf and path.suffix.lower() != ".pdf":
        targets.append(path.with_suffix(".pdf"))
    written = []
    for target in targets:
        fmt = target.suffix.lower().lstrip(".")
        tmp = target.with_name(f".{target.stem}.tmp-{os.getpid()}.{fmt}")
        try:
            fig.savefig(tmp, format=fmt, dpi=dpi, bbox_inches="tight")
            os.replace(tmp, target)
        finally:
            if tmp.exists():
                tmp.unlink()
        written.append(target)
    return written



#: Points of the standard grid of roses: the equator and 30 N/S at four longitudes, anti-Saturnian first.
STANDARD_ROSE_POINTS: tuple[tuple[float, float], ...] = (
    (0.0, 180.0), (0.0, 270.0), (0.0, 0.0), (0.0, 90.0),
    (30.0, 180.0), (30.0, 270.0), (-30.0, 180.0), (-30.0, 270.0),
)  # fmt: skip


def write_standard_figures(
    clim: xr.Dataset,
    out_dir: str | os.PathLike,
    *,
    flux: xr.Dataset | None = None,
    pdf: bool = False,
    prefix: str = "",
) -> list[Path]:
    """Write the standard figures of a climatology (what ``titanflux demo`` shows).

    ``rose_equatorial_band.png`` (area-weighted rose of 30 S - 30 N), ``roses.png`` (grid at
    :data:`STANDARD_ROSE_POINTS`), ``map.png`` (Figure S7 style, roses inset at the anti-Saturnian point and
    two more) and, when the flux dataset is given, ``figure_s5.png`` (u* histograms, thresholds from ``clim``).

    Parameters
    ----------
    clim : xarray.Dataset
        Climatology (computed or lazy; it is loaded).
    out_dir : str or path-like
        Existing folder.
    flux : xarray.Dataset, optional
        The flux dataset the climatology came from, for Figure S5.
    pdf : bool
        Also write PDFs.
    prefix : str
        File-name prefix.

    Returns
    -------
    list of pathlib.Path
        Written files.
    """
    out = Path(out_dir)
    clim = clim.load()
    written: list[Path] = []
    figures = {
        "rose_equatorial_band": plot_rose_statistics(band_statistics(clim), title="Drift rose, equatorial band "
                                                     f"{_lat_band(*EQUATORIAL_BAND)} (area-weighted)"),
        "roses": plot_roses(clim, STANDARD_ROSE_POINTS),
        "map": plot_map(clim, rose_points=[ANTI_SATURNIAN_POINT, (0.0, 60.0), (0.0, 300.0)]),
    }  # fmt: skip
    if flux is not None:
        locations = equatorial_locations(23)
        u_all, w, cells = ustar_samples(flux, [ANTI_SATURNIAN_POINT, *locations])
        it = float(np.asarray(clim["u_star_it"]).flat[0])
        ft = float(np.asarray(clim["u_star_ft"]).flat[0])
        figures["figure_s5"] = plot_ustar_histograms(
            u_all[:, 0], u_all[:, 1:], u_star_it=it, u_star_ft=ft, weights_point=w, weights_band=w,
            point_label=f"anti-Saturnian point, grid cell at {_latlon(*cells[0])}")  # fmt: skip
    for name, fig in figures.items():
        written += savefig(fig, out / f"{prefix}{name}.png", pdf=pdf)
    return written
