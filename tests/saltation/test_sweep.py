"""Tests of the threshold-table sweep (titanflux.saltation.sweep), the table's new columns and the CLI."""

import dataclasses
import json

import numpy as np
import pytest

from titanflux.cli import main
from titanflux.environment import Earth, Titan
from titanflux.physics.splash import SplashCoefficients
from titanflux.physics.thresholds import ThresholdTable
from titanflux.saltation import SaltationSettings, SweepConfig, simulate_table
from titanflux.saltation import sweep as SW
from titanflux.tables import load_threshold_table, read_threshold_table, write_threshold_table

TINY = SaltationSettings(n_slots=64, threshold_slots=64, n_burn=2, min_batches=2, max_iterations=12, rel_tol=0.3,
                         threshold_seeds=(2, 2), threshold_time=0.5, t_iteration=0.3, threads=1)


def _table(**kw):
    args = dict(d=[1e-4, 2e-4, 3e-4], beta=[0.0, 0.02], u_star_it=np.full((3, 2), 0.03), u_star_ft=np.full((3, 2), 0.1),
                C=np.full((3, 2), 3.0), u_star_it_stderr=np.full((3, 2), 1e-4), flag=np.array([[0, 1], [2, 0], [0, 8]]),
                default_beta=0.02, version="0.1.0", seed="7", settings='{"n_slots": 1024}', name="t", planet="titan")
    args.update(kw)
    return ThresholdTable(**args)


@pytest.mark.parametrize("suffix", [".csv", ".nc"])
def test_table_with_stderr_flags_and_default_beta_round_trips(tmp_path, suffix):
    t = _table(u_star_it=np.array([[0.03, 0.04], [0.031, 0.041], [0.032, 0.042]]))
    p = write_threshold_table(t, tmp_path / f"t{suffix}")
    r = read_threshold_table(p)
    np.testing.assert_array_equal(r.u_star_it, t.u_star_it)
    np.testing.assert_array_equal(r.u_star_it_stderr, t.u_star_it_stderr)
    np.testing.assert_array_equal(r.flag, t.flag)
    assert (r.default_beta, r.version, r.seed, r.settings) == (0.02, "0.1.0", "7", '{"n_slots": 1024}')
    # a lookup without beta uses the marked preset beta; with beta it interpolates
    assert float(r.lookup(2e-4).u_star_it) == pytest.approx(0.041)
    assert float(r.lookup(2e-4, 0.01).u_star_it) == pytest.approx(0.036)
    assert r.flags_at(3e-4) == 8 and r.flags_at(2e-4, 0.0) == 2


def test_old_tables_read_unchanged_and_new_columns_are_checked():
    old = load_threshold_table("titan_paper")
    assert old.u_star_it_stderr is None and old.flag is None and old.default_beta is None
    assert float(old.lookup(250e-6).u_star_it) == pytest.approx(0.03)
    with pytest.raises(ValueError, match="stderr"):
        _table(u_star_it_stderr=np.full((3, 2), -1.0))
    with pytest.raises(ValueError, match="flag"):
        _table(flag=np.full((3, 2), 0.5))
    with pytest.raises(ValueError, match="default_beta"):
        _table(default_beta=0.5)
    with pytest.raises(ValueError, match="pass beta"):
        _table(default_beta=None).lookup(2e-4)


@pytest.fixture(scope="module")
def sweep(tmp_path_factory):
    folder = tmp_path_factory.mktemp("sweep")
    # with the provisional placeholders, so that the test sees the label carried into the table
    settings = dataclasses.replace(TINY, coeffs=SplashCoefficients.named("provisional"))
    cfg = SweepConfig(env=Titan(), settings=settings, rel_tol=0.3, u_ratios=(1.5, 3.0), seed=3)
    t = simulate_table(cfg, [2e-4, 3e-4], [0.01, 0.02], out=folder / "t.nc", scheduler="threads:2", progress=False,
                       name="tiny", command="test command", default_beta=0.02)
    return cfg, folder, t


def test_sweep_writes_a_table_with_provenance(sweep):
    cfg, folder, t = sweep
    r = read_threshold_table(folder / "t.nc")
    assert r.command == "test command" and r.provisional and "PROVISIONAL" in r.source
    assert "mu = 0.13," in r.source  # the coefficient set it was made with
    assert r.default_beta == 0.02 and r.planet == "titan" and json.loads(r.settings)["n_slots"] == 64
    assert r.u_star_it.shape == (2, 2) and np.all(r.u_star_it > 0) and np.all(r.C > 0)
    assert np.all(r.u_star_ft[:, 0] == r.u_star_ft[:, 1])  # the fluid threshold does not depend on beta
    assert r.flag.dtype.kind == "i" and r.u_star_it_stderr is not None
    assert len(list((folder / "t.nc.nodes").glob("node_*.json"))) == 4


def test_sweep_resumes_from_node_files_and_does_not_depend_on_the_scheduler(sweep, monkeypatch):
    cfg, folder, t = sweep

    def boom(*a, **k):
        raise AssertionError("a finished node was computed again")

    monkeypatch.setattr(SW, "compute_node", boom)
    # same output: every node is read back, none recomputed
    r = simulate_table(cfg, [2e-4, 3e-4], [0.01, 0.02], out=folder / "t.nc", scheduler="synchronous", progress=False,
                       name="tiny", command="test command", default_beta=0.02)
    np.testing.assert_array_equal(r.u_star_it, t.u_star_it)
    monkeypatch.undo()
    # one node recomputed in process (synchronous) equals the one computed on a thread pool
    node = json.loads(next((folder / "t.nc.nodes").glob("node_d2*_b1*.json")).read_text())["result"]
    fresh = SW.compute_node(cfg, 2e-4, 0.01, SW.node_seed(3, 0, 0))
    assert fresh["u_star_it"] == node["u_star_it"] and fresh["C"] == node["C"]
    # node files of another configuration are refused
    other = dataclasses.replace(cfg, seed=4)
    with pytest.raises(ValueError, match="another sweep configuration"):
        simulate_table(other, [2e-4, 3e-4], [0.01, 0.02], out=folder / "t.nc", scheduler="synchronous", progress=False)


def test_sweep_input_errors(tmp_path):
    cfg = SweepConfig(env=Earth(), settings=TINY)
    with pytest.raises(ValueError, match="d values"):
        simulate_table(cfg, [-1e-4], out=tmp_path / "x.nc", scheduler="synchronous")
    with pytest.raises(ValueError, match="beta values"):
        simulate_table(cfg, [1e-4], [-0.1], out=tmp_path / "x.nc", scheduler="synchronous")
    with pytest.raises(ValueError, match="scheduler"):
        simulate_table(cfg, [1e-4], out=tmp_path / "x.nc", scheduler="mpi")
    with pytest.raises(ValueError, match="directory"):
        simulate_table(cfg, [1e-4], out=tmp_path, scheduler="synchronous")


def test_cli_thresholds_simulate_and_the_lookup_command_still_work(tmp_path, capsys, monkeypatch):
    """The CLI builds the sweep from its arguments and records the command; the node computation is replaced by a
    stand-in here (the sweep itself is tested above), so the test checks the plumbing only."""
    seen = []

    def fake(config, d, beta, seed, threads=None):
        seen.append((config.env.name, config.settings.n_slots, config.rel_tol, config.u_ratios, d, beta))
        return {"u_star_it": 0.2 + d, "u_star_it_stderr": 1e-3, "u_star_ft": 0.3, "C": 2.7, "flag": 0}

    monkeypatch.setattr(SW, "compute_node", fake)
    out = tmp_path / "thresholds_tiny.csv"
    rc = main(["thresholds", "simulate", "--planet", "earth", "--d", "250", "400", "-o", str(out), "--scheduler",
               "synchronous", "--slots", "128", "--rel-tol", "0.3", "--u-ratios", "1.5", "3", "-q"])
    assert rc == 0
    assert sorted(seen) == [("earth", 128, 0.3, (1.5, 3.0), 250e-6, 0.0), ("earth", 128, 0.3, (1.5, 3.0), 400e-6, 0.0)]
    t = read_threshold_table(out)
    assert t.beta is None and t.name == "tiny" and "thresholds simulate --planet earth --d 250 400" in t.command
    assert "--slots 128" in t.command and np.allclose(t.u_star_it, [0.20025, 0.2004])
    assert main(["thresholds", "--planet", "earth", "--table", str(out), "--d", "300"]) == 0
    assert "u*it table" in capsys.readouterr().out
    assert main(["thresholds", "simulate", "--planet", "earth", "-o", str(out), "--rel-tol", "2"]) == 2
    assert main(["thresholds", "simulate", "--planet", "titan", "-o", str(out), "--slots", "100"]) == 2
    assert main(["thresholds", "simulate", "--planet", "titan", "-o", str(out), "--threshold-slots", "100"]) == 2
