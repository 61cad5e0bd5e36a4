"""Fluid threshold (Shao & Lu form, physics.md 1.1/10.1), threshold tables and the ``thresholds`` CLI."""

import math

import numpy as np
import pytest

from titanflux.cli import main
from titanflux.environment import Earth, Thresholds, Titan, paper_titan_thresholds
from titanflux.physics.splash import SplashCoefficients
from titanflux.physics.thresholds import (
    ThresholdTable,
    fluid_threshold,
    fluid_threshold_shao_lu,
    shao_lu_minimum,
)
from titanflux.tables import (
    available_tables,
    default_threshold_table,
    earth_impact_threshold_measurements,
    load_threshold_table,
    read_threshold_table,
    write_threshold_table,
)

# ---- Shao & Lu ---------------------------------------------------------------------------------------


def test_titan_preset_gives_paper_fluid_threshold():
    # the Titan preset's gamma is tuned to the supplement's u*ft = 0.12 m/s at d = 250 um (physics.md 10.1)
    assert fluid_threshold_shao_lu(250e-6, Titan()) == pytest.approx(0.12, abs=1e-9)


@pytest.mark.parametrize(
    "gamma, u200, u300",
    [(0.0, 0.024, 0.029), (1.0e-3, 0.110, 0.093), (1.75e-3, 0.144, 0.120)],
)
def test_titan_values_of_physics_md_table(gamma, u200, u300):
    # physics.md section 1.1 table (Titan rho_f = 5.3, rho_p = 910, g = 1.352)
    u = fluid_threshold_shao_lu(np.array([200e-6, 300e-6]), Titan(), gamma=gamma)
    assert u == pytest.approx([u200, u300], abs=1.5e-3)


def test_cohesionless_limit_scales_as_sqrt_d():
    env = Titan()
    u = fluid_threshold_shao_lu(np.array([1e-4, 4e-4]), env, gamma=0.0)
    assert u[1] / u[0] == pytest.approx(2.0, rel=1e-12)
    assert u[0] == pytest.approx(math.sqrt(0.0123 * (910 - 5.3) * 1.352 * 1e-4 / 5.3), rel=1e-12)


def test_earth_values_and_minimum():
    env = Earth()
    u = fluid_threshold_shao_lu(np.array([100e-6, 200e-6, 300e-6]), env)
    assert np.all((u > 0.19) & (u < 0.30))  # sand on Earth: ~0.2-0.3 m/s
    d = np.geomspace(10e-6, 1e-3, 4001)
    ud = fluid_threshold_shao_lu(d, env)
    d_num = d[np.argmin(ud)]
    assert 70e-6 < d_num < 100e-6  # the known minimum of Shao & Lu near 70-100 um
    d_star, u_star = shao_lu_minimum(env)
    assert d_num == pytest.approx(d_star, rel=2e-3)
    assert ud.min() == pytest.approx(u_star, rel=1e-6)
    assert fluid_threshold_shao_lu(d_star, env) == pytest.approx(u_star, rel=1e-12)


def test_shao_lu_validation_and_shape():
    env = Titan()
    assert fluid_threshold_shao_lu(np.full((3, 2), 2e-4), env).shape == (3, 2)
    assert isinstance(fluid_threshold_shao_lu(2e-4, env), float)
    for bad in (0.0, -1e-4, np.nan, [2e-4, np.inf]):
        with pytest.raises(ValueError, match="d"):
            fluid_threshold_shao_lu(bad, env)
    with pytest.raises(ValueError, match="gamma"):
        fluid_threshold_shao_lu(2e-4, env, gamma=-1.0)
    with pytest.raises(ValueError, match="gamma"):
        shao_lu_minimum(env, gamma=0.0)


def test_fluid_threshold_prescribed_forms():
    env = Titan()
    d = np.array([150e-6, 250e-6])
    assert fluid_threshold(d, env) == pytest.approx(fluid_threshold_shao_lu(d, env), rel=1e-15)
    assert np.array_equal(fluid_threshold(d, env, prescribed=0.12), [0.12, 0.12])
    nodes = np.array([100e-6, 400e-6])
    vals = np.array([0.2, 0.1])
    # linear in log d: the geometric mean of the nodes gets the mean value
    assert fluid_threshold(200e-6, env, prescribed=(nodes, vals)) == pytest.approx(0.15, rel=1e-12)
    assert fluid_threshold(nodes, env, prescribed=(nodes, vals)).tolist() == vals.tolist()
    with pytest.raises(ValueError, match="outside the table range"):
        fluid_threshold(50e-6, env, prescribed=(nodes, vals))
    assert fluid_threshold(50e-6, env, prescribed=(nodes, vals), extrapolate=True) == 0.2
    table = load_threshold_table("titan_paper")
    assert fluid_threshold(250e-6, env, prescribed=table) == 0.12
    with pytest.raises(ValueError, match="gamma"):
        fluid_threshold(d, env, prescribed=0.12, gamma=1e-3)
    with pytest.raises(ValueError, match="prescribed"):
        fluid_threshold(d, env, prescribed=-0.1)


# ---- tables ------------------------------------------------------------------------------------------


def _table_1d():
    return ThresholdTable(
        d=[100e-6, 200e-6, 400e-6],
        u_star_it=[0.05, 0.04, 0.02],
        u_star_ft=[0.20, 0.13, 0.10],
        C=[2.0, 2.5, 3.0],
        source="unit test",
        provisional=True,
        command="pytest",
        name="t1",
        planet="titan",
        notes="two\nlines",
        column_origin={"u_star_it": "made up", "C": "also made up"},
    )


def _table_2d():
    d = np.array([100e-6, 300e-6])
    beta = np.array([0.0, 0.01, 0.02])
    it = np.array([[0.02, 0.03, 0.04], [0.025, 0.035, 0.05]])
    return ThresholdTable(
        d=d, beta=beta, u_star_it=it, u_star_ft=4 * it, C=np.full((2, 3), 2.5),
        source="unit test 2d", provisional=False, command="pytest", name="t2",
        column_origin={"beta": "grid"},
    )


def _assert_same(a: ThresholdTable, b: ThresholdTable):
    assert np.array_equal(a.d, b.d)
    assert (a.beta is None) == (b.beta is None)
    if a.beta is not None:
        assert np.array_equal(a.beta, b.beta)
    for k in ("u_star_it", "u_star_ft", "C"):
        assert np.array_equal(getattr(a, k), getattr(b, k))
    for k in ("source", "provisional", "command", "name", "planet", "notes", "column_origin"):
        assert getattr(a, k) == getattr(b, k), k


@pytest.mark.parametrize("make", [_table_1d, _table_2d])
def test_csv_round_trip(tmp_path, make):
    t = make()
    path = write_threshold_table(t, tmp_path / "t.csv")
    text = path.read_text()
    assert text.startswith("#") and "# source: " in text and "# command: pytest" in text
    _assert_same(t, read_threshold_table(path))
    assert not list(tmp_path.glob(".*tmp"))  # no temporary file left behind


@pytest.mark.parametrize("make", [_table_1d, _table_2d])
def test_netcdf_round_trip(tmp_path, make):
    t = make()
    path = write_threshold_table(t, tmp_path / "t.nc")
    _assert_same(t, load_threshold_table(str(path)))


def test_lookup_exact_at_nodes_and_log_linear():
    t = _table_1d()
    v = t.lookup(t.d)
    assert v.u_star_it.tolist() == t.u_star_it.tolist()
    assert v.u_star_ft.tolist() == t.u_star_ft.tolist()
    assert v.C.tolist() == t.C.tolist()
    mid = t.lookup(math.sqrt(100e-6 * 200e-6))  # halfway in log d
    assert mid.u_star_ft == pytest.approx(0.165, rel=1e-12)
    assert mid.C == pytest.approx(2.25, rel=1e-12)
    field = np.full((4, 5), 150e-6)
    assert t.lookup(field).u_star_it.shape == (4, 5)


def test_lookup_2d_bilinear():
    t = _table_2d()
    for i, d in enumerate(t.d):
        for j, b in enumerate(t.beta):
            assert t.lookup(d, b).u_star_it == t.u_star_it[i, j]
    v = t.lookup(math.sqrt(100e-6 * 300e-6), 0.015)
    expected = 0.25 * (0.03 + 0.04 + 0.035 + 0.05)
    assert v.u_star_it == pytest.approx(expected, rel=1e-12)
    assert v.u_star_ft == pytest.approx(4 * expected, rel=1e-12)
    out = t.lookup(np.array([100e-6, 300e-6]), np.array([[0.0], [0.02]]))
    assert out.u_star_it.shape == (2, 2)
    with pytest.raises(ValueError, match="beta"):
        t.lookup(100e-6)
    with pytest.raises(ValueError, match="beta"):
        t.lookup(100e-6, 0.03)
    assert t.lookup(100e-6, 0.03, extrapolate=True).u_star_it == 0.04


def test_lookup_range_errors_and_extrapolation():
    t = _table_1d()
    with pytest.raises(ValueError, match="outside the table range"):
        t.lookup(50e-6)
    with pytest.raises(ValueError, match="outside the table range"):
        t.lookup([200e-6, 1e-3])
    assert t.lookup([50e-6, 1e-3], extrapolate=True).u_star_ft.tolist() == [0.20, 0.10]
    with pytest.raises(ValueError, match="no beta axis"):
        t.lookup(200e-6, beta=0.01)
    with pytest.raises(ValueError, match="d"):
        t.lookup(-1.0)


def test_table_validation():
    with pytest.raises(ValueError, match="increasing"):
        ThresholdTable(d=[2e-4, 1e-4], u_star_it=[0.1, 0.1], u_star_ft=[0.2, 0.2], C=[1, 1])
    with pytest.raises(ValueError, match="shape"):
        ThresholdTable(d=[1e-4, 2e-4], u_star_it=[0.1], u_star_ft=[0.2, 0.2], C=[1, 1])
    with pytest.raises(ValueError, match="u_star_ft"):
        ThresholdTable(d=[1e-4], u_star_it=[0.1], u_star_ft=[np.nan], C=[1])


def test_csv_reader_errors(tmp_path):
    p = tmp_path / "bad.csv"
    p.write_text("# name: x\nd_m,u_star_it_m_s,C\n0.0001,0.1,2\n")
    with pytest.raises(ValueError, match="missing column"):
        read_threshold_table(p)
    header = "d_m,beta_N_m,u_star_it_m_s,u_star_ft_m_s,C\n"
    p.write_text(header + "1e-4,0,0.1,0.2,2\n1e-4,0.01,0.1,0.2,2\n2e-4,0,0.1,0.2,2\n")
    with pytest.raises(ValueError, match="grid"):
        read_threshold_table(p)
    other = tmp_path / "table.txt"
    other.write_text("x")
    with pytest.raises(ValueError, match="format"):
        read_threshold_table(other)
    with pytest.raises(FileNotFoundError):
        read_threshold_table(tmp_path / "missing.csv")


def test_to_thresholds():
    t = _table_1d()
    th = t.to_thresholds(200e-6)
    assert isinstance(th, Thresholds)
    assert (th.u_star_it, th.u_star_ft, th.C, th.provisional) == (0.04, 0.13, 2.5, True)
    assert "unit test" in th.source and "200" in th.source
    with pytest.raises(ValueError, match="pass d"):
        t.to_thresholds()
    with pytest.raises(ValueError, match="single"):
        t.to_thresholds([1e-4, 2e-4])


# ---- shipped tables ----------------------------------------------------------------------------------


def test_shipped_titan_paper_is_the_paper():
    assert {"titan_paper", "titan_shao_lu", "earth_shao_lu"} <= set(available_tables())
    t = load_threshold_table("titan_paper")
    assert t.name == "titan_paper" and t.provisional and t.planet == "titan"
    paper = paper_titan_thresholds()
    th = t.to_thresholds()
    assert (th.u_star_it, th.u_star_ft, th.C) == (paper.u_star_it, paper.u_star_ft, paper.C) == (0.03, 0.12, 2.5)
    assert t.d.tolist() == [250e-6]
    assert "S5" in t.column_origin["u_star_it"] and "S5" in t.column_origin["u_star_ft"]
    assert "provisional" in t.column_origin["C"]


@pytest.mark.parametrize("name, env, ratio", [("titan_shao_lu", Titan(), 0.25), ("earth_shao_lu", Earth(), 0.82)])
def test_shipped_shao_lu_tables_match_presets(name, env, ratio):
    t = load_threshold_table(name)
    assert t.provisional and t.planet == env.name
    assert t.u_star_ft == pytest.approx(fluid_threshold_shao_lu(t.d, env), rel=1e-12)
    assert t.u_star_it == pytest.approx(ratio * t.u_star_ft, rel=1e-12)
    assert "Shao & Lu" in t.column_origin["u_star_ft"] and t.command.startswith("titanflux thresholds")


def test_titan_grid_table_contains_paper_point():
    v = load_threshold_table("titan_shao_lu").lookup(250e-6)
    assert (v.u_star_it, v.u_star_ft) == pytest.approx((0.03, 0.12), abs=1e-12)


def test_unknown_table():
    with pytest.raises(FileNotFoundError, match="titan_paper"):
        load_threshold_table("no_such_table")


def test_earth_impact_threshold_measurements():
    m = earth_impact_threshold_measurements()
    assert m["d"].size == 18 and set(m["source"]) == {
        "Bagnold1937", "Chepil1945", "IversenRasmussen1994", "LiMcKennaNeuman2012"}
    # Chepil's aggregates scaled to quartz density (values rounded in the file)
    assert m["d_quartz_equiv"] == pytest.approx(m["d"] * m["rho_p"] / 2650.0, rel=5e-3)
    assert np.all((m["u_star_it"] > 0.1) & (m["u_star_it"] < 0.6))


# ---- CLI ---------------------------------------------------------------------------------------------


def test_cli_default(capsys):
    """The default is the preset's table (the simulator's), marked provisional; the paper's stays selectable."""
    assert main(["thresholds"]) == 0
    out = capsys.readouterr().out
    assert Titan().threshold_table in out and "0.1200" in out and "provisional" in out
    assert "titanflux thresholds simulate" in out  # its provenance: the command that made it
    assert main(["thresholds", "--table", "titan_paper"]) == 0
    out = capsys.readouterr().out
    assert "titan_paper" in out and "0.1200" in out and "0.0300" in out


def test_cli_out_of_range_and_earth(capsys):
    assert main(["thresholds", "--d", "100", "250", "--table", "titan_paper"]) == 0
    out = capsys.readouterr().out
    assert "outside the table's d range" in out and "0.1858" in out  # Shao & Lu at 100 um on Titan
    assert main(["thresholds", "--planet", "earth", "--d", "80"]) == 0
    assert "0.2060" in capsys.readouterr().out  # Earth Shao & Lu minimum (~0.206 m/s near 80 um)
    assert main(["thresholds", "--list"]) == 0
    assert "titan_shao_lu" in capsys.readouterr().out


def test_cli_write_and_read_table(tmp_path, capsys):
    path = tmp_path / "mine.nc"
    argv = ["thresholds", "--d", "200", "300", "--write-shao-lu", str(path), "--it-ratio", "0.3", "--name", "mine"]
    assert main(argv) == 0
    t = load_threshold_table(path)
    assert t.name == "mine" and t.u_star_it == pytest.approx(0.3 * t.u_star_ft)
    capsys.readouterr()
    assert main(["thresholds", "--table", str(path), "--d", "250", "--planet", "earth"]) == 0
    out = capsys.readouterr().out
    assert "mine" in out and "for 'titan'" in out


def test_cli_errors(capsys):
    assert main(["thresholds", "--table", "nonexistent_table"]) == 2
    assert "error" in capsys.readouterr().err
    assert main(["thresholds", "--d", "-5"]) == 2
    assert main(["thresholds", "--write-shao-lu", "x.csv"]) == 2


@pytest.mark.parametrize("env, name", [(Titan(), "titan_simulated"), (Earth(), "earth_simulated")])
def test_the_presets_default_to_the_simulated_tables(env, name):
    """The saltation simulator's tables are the package defaults (decided in environment.py only); they carry
    their provenance: the command that made them, the version, seed and settings, the stderr of u*it, the node
    flags, and the provisional mark of the splash coefficients."""
    t = default_threshold_table(env)
    assert env.threshold_table == name and t.name == name and t.planet == env.name
    # the table inherits the provisional label of the splash coefficients it was made with (the default set)
    assert t.provisional == SplashCoefficients().provisional and ("PROVISIONAL" in t.source) == t.provisional
    assert t.command.startswith(f"titanflux thresholds simulate --planet {env.name}")
    assert t.version and t.seed and t.settings and t.u_star_it_stderr is not None and t.flag is not None
    assert np.all(t.u_star_it_stderr < 0.05 * t.u_star_it)
    assert t.d[0] <= 80e-6 and t.d[-1] >= 2e-3
    v = t.lookup(env.d_mean)
    if env.name == "titan":
        assert t.default_beta == env.beta_splash and t.beta[0] == 0.0 and t.beta[-1] == pytest.approx(0.05)
        assert 0.025 < v.u_star_it < 0.036  # supplement S5: ~0.03 m/s
        assert v.u_star_ft == pytest.approx(0.12, rel=1e-3)
    else:
        assert t.beta is None
        assert v.u_star_it == pytest.approx(0.192, rel=0.10)  # Bagnold (1937), 0.24 mm
    assert 1.0 < v.C < 6.0
