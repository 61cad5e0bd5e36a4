"""titanflux.pipeline: the demo as library functions -- steps, resume, interruption, recorded commands."""

from __future__ import annotations

import os
import shlex

import matplotlib.image as mpimg
import numpy as np
import pytest
import xarray as xr
from PIL import Image

from titanflux import __version__, pipeline
from titanflux.cli import main
from titanflux.core.atomic import atomic_output
from titanflux.environment import Titan
from titanflux.plotting import STANDARD_FIGURES
from titanflux.tables import default_threshold_table

#: a short run: 0.01 Titan year, daily (108 steps); the netCDF steps and one figure
SHORT = {"years": 0.01, "interval": "1d", "progress": False}
FIRST = ["synthesize", "fluxes", "climatology", "rose_antisaturnian"]


@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    out = tmp_path_factory.mktemp("demo")
    lines: list[str] = []
    return pipeline.run_demo(out, steps=FIRST, log=lines.append, **SHORT), lines


def _history(path) -> str:
    with xr.open_dataset(path, decode_times=False) as ds:
        return ds.attrs["history"]


def test_steps_registry_lists_the_demo_in_order():
    names = list(pipeline.DEMO_STEPS)
    assert names[:3] == ["synthesize", "fluxes", "climatology"]
    assert names[3:] == list(STANDARD_FIGURES)  # every standard figure is a step
    outputs = [o for s in pipeline.DEMO_STEPS.values() for o in s.outputs]
    assert outputs[:3] == ["tam_like_year.nc", "flux.nc", "climatology.nc"] and len(set(outputs)) == len(outputs)
    with pytest.raises(ValueError, match="demo step.*synthesize"):
        pipeline.DEMO_STEPS["dunes"]


def test_run_demo_writes_outputs_with_their_commands(demo):
    result, lines = demo
    assert [s.name for s in result.steps] == FIRST and not result.skipped
    out = result.out_dir
    assert sorted(os.listdir(out)) == sorted(["tam_like_year.nc", "flux.nc", "climatology.nc",
                                              "rose_antisaturnian.png"])  # fmt: skip
    assert result.outputs["climatology.nc"] == out / "climatology.nc"
    assert all(s.seconds > 0 for s in result.steps)
    synth = result.step("synthesize").command
    gcm = shlex.quote(str(out / "tam_like_year.nc"))
    assert synth == f"titanflux synth -o {gcm} --interval 1d --years 0.01 --seed 0"
    # each output's history starts with its equivalent command; the inputs' histories follow
    for name, step in (("tam_like_year.nc", "synthesize"), ("flux.nc", "fluxes"), ("climatology.nc", "climatology")):
        first = _history(out / name).split("\n")[0]
        assert first.endswith(f": {result.step(step).command} (titanflux {__version__})"), first
    assert synth in _history(out / "climatology.nc")
    with Image.open(out / "rose_antisaturnian.png") as im:
        assert result.step("rose_antisaturnian").command in im.text["History"]
    assert lines[0].startswith("[1/4] synthetic TAM-like Titan year: titanflux synth ")
    assert lines[-1].startswith("demo finished in ")
    with xr.open_dataset(out / "climatology.nc") as clim:
        assert "region" in clim.dims and clim.sizes["year"] == 1  # the anti-Saturnian point is summarised
        # the demo uses the preset's simulated table, and its outputs carry the table's provisional label
        assert Titan().threshold_table in clim.attrs["thresholds_source"]
        prov = default_threshold_table(Titan()).provisional
        assert clim.attrs["thresholds_provisional"] == str(prov).lower()
        assert ("PROVISIONAL" in clim.attrs["thresholds_source"]) == prov


def test_recorded_commands_reproduce_the_outputs(demo, tmp_path):
    result, _ = demo
    out = result.out_dir
    for step, name in (("climatology", "climatology.nc"), ("rose_antisaturnian", "rose_antisaturnian.png")):
        argv = shlex.split(result.step(step).command)[1:]
        target = out / name
        kept = tmp_path / name
        os.replace(target, kept)
        try:
            assert main([*argv, *(["-q"] if step == "climatology" else [])]) == 0
            if name.endswith(".nc"):
                with xr.open_dataset(kept) as a, xr.open_dataset(target) as b:
                    xr.testing.assert_identical(a.drop_attrs(), b.drop_attrs())
            else:
                assert np.array_equal(mpimg.imread(kept), mpimg.imread(target))
        finally:
            os.replace(kept, target)


def test_resume_skips_finished_steps_and_force_redoes_them(demo):
    result, _ = demo
    out = result.out_dir
    before = {p: p.stat().st_mtime_ns for p in result.outputs.values()}
    lines: list[str] = []
    again = pipeline.run_demo(out, steps=FIRST, log=lines.append, **SHORT)
    assert again.skipped == tuple(FIRST) and all(s.seconds == 0 for s in again.steps)
    assert sum("skipped" in line for line in lines) == 4
    assert {p: p.stat().st_mtime_ns for p in again.outputs.values()} == before
    redo = pipeline.run_demo(out, steps=["rose_antisaturnian"], resume=False, **SHORT)
    rose = out / "rose_antisaturnian.png"
    assert not redo.skipped and rose.stat().st_mtime_ns > before[rose]


def test_an_interrupted_step_leaves_nothing_and_the_rerun_completes(tmp_path, monkeypatch):
    from titanflux.synthetic import writer

    class Interrupt(KeyboardInterrupt):
        pass

    class Bar:
        def __init__(self, *args, **kwargs):
            pass

        def __enter__(self):
            return self

        def __exit__(self, *exc):
            return False

        def update(self, n):
            raise Interrupt

    with monkeypatch.context() as m:
        m.setattr(writer, "_progress_bar", Bar)
        with pytest.raises(Interrupt):
            pipeline.run_demo(tmp_path, years=0.1, interval="1d", steps=["synthesize"], progress=False)
    assert os.listdir(tmp_path) == []  # neither the file nor its temporary
    result = pipeline.run_demo(tmp_path, years=0.002, interval="1d", steps=["synthesize"], progress=False)
    assert not result.skipped and os.listdir(tmp_path) == ["tam_like_year.nc"]


def test_a_new_step_is_one_step_object(tmp_path):
    """What a later step (dune maps, the GCM plugin) adds: a Step that writes atomically and names its command."""

    def note(config):
        with atomic_output(config.path("note.txt")) as tmp:
            tmp.write_text(f"seed {config.seed}\n")

    step = pipeline.Step("note", "a note", ("note.txt",), note, lambda c: ["thresholds", "--list"])
    result = pipeline.run_demo(tmp_path, steps=[step], seed=3, **SHORT)
    assert (tmp_path / "note.txt").read_text() == "seed 3\n"
    assert result.step("note").command == "titanflux thresholds --list"
    assert pipeline.run_demo(tmp_path, steps=[step], **SHORT).skipped == ("note",)
    broken = pipeline.Step("broken", "writes nothing", ("missing.txt",), lambda c: None, lambda c: [])
    with pytest.raises(RuntimeError, match="missing.txt"):
        pipeline.run_demo(tmp_path, steps=[broken], **SHORT)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [({"years": 0.0}, "years"), ({"years": float("nan")}, "years"), ({"seed": -1}, "seed"),
     ({"interval": "soon"}, "interval"), ({"steps": ["synthesize", "dunes"]}, "demo step")],
)  # fmt: skip
def test_bad_arguments_raise_before_anything_runs(tmp_path, kwargs, match):
    out = tmp_path / "never"
    with pytest.raises(ValueError, match=match):
        pipeline.run_demo(out, **{**SHORT, **kwargs})
    assert not out.exists()
