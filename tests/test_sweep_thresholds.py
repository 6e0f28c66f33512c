"""The thresholds of cessation series in sweep archives (sedxr.sweep.cessation_thresholds),
checked against the per-run fit and the model on a committed campaign archive."""

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

import sedxr
from sedxr import sweep
from sedxr.analysis import threshold_from_load
from sedxr.cli import main

ARCHIVE = Path(__file__).resolve().parents[1] / "examples" / "campaign_bedload_ga100"


def test_each_series_is_its_runs_fit_beside_the_model():
    table = sweep.cessation_thresholds(ARCHIVE)
    man = json.loads((ARCHIVE / "manifest.json").read_text())
    done = [e for e in man["runs"].values() if e["status"] == "done"]
    assert table.sizes["series"] == len(done) == 2
    assert list(table.s.values) == sorted(table.s.values)
    for i in range(table.sizes["series"]):
        row = table.isel(series=i)
        with xr.open_dataset(ARCHIVE / str(row.file.item())) as ds:
            ds = ds.load()
        fit = threshold_from_load(ds, m_err="M_sem", on_error="nan", levels=None)
        assert float(row.theta_rt) == float(fit.theta_rt)
        assert float(row.theta_rt_std) == float(fit.theta_rt_std)
        model = float(sedxr.rebound_threshold(float(row.s), float(row.Ga), drag="sphere").theta_rt)
        assert float(row.theta_rt_model) == model
        assert float(row.ratio) == pytest.approx(float(fit.theta_rt) / model, rel=1e-12)
        entry = next(e for e in done if e["file"] == row.file.item())
        assert float(row.wall_time) == pytest.approx(entry["wall_time"], rel=1e-12)  # ran in one go
        assert np.isnan(float(row.stages_cpu_time))  # run before stages recorded their CPU time
        assert int(row.seed) == entry["spec"]["point"]["seed"]
        # grain volumes at the lowest fitted stage: its load (ceased stages have M = 0) over the slab
        lowest = float(fit.used.where(fit.used, drop=True).Theta.min())
        m_low = float(ds.M.sel(Theta=lowest))
        assert float(row.grains) == pytest.approx(m_low * float(row.length) / (np.pi / 6), rel=1e-12)
    assert table.theta_rt_model.attrs["units"] == "1"


def test_grains_in_transport_is_nan_without_a_threshold():
    ds = xr.Dataset({"M": ("Theta", [0.02, 0.01])}, coords={"Theta": [0.2, 0.1]})
    fit = xr.Dataset({"theta_rt": np.nan, "used": ("Theta", [True, True])}, coords={"Theta": [0.1, 0.2]})
    assert np.isnan(sweep.thresholds.grains_in_transport(ds, fit, 400.0))
    fit["theta_rt"] = 0.05
    assert sweep.thresholds.grains_in_transport(ds, fit, 400.0) == pytest.approx(0.01 * 400 / (np.pi / 6))
    fit["used"] = ("Theta", [False, True])  # the lowest fitted stage is Theta = 0.2
    assert sweep.thresholds.grains_in_transport(ds, fit, 400.0) == pytest.approx(0.02 * 400 / (np.pi / 6))


def _series(theta, seeds, s=2.65):
    n = len(theta)
    return xr.Dataset({"theta_rt": ("series", theta), "theta_rt_model": ("series", [0.05] * n),
                       "wall_time": ("series", [100.0] * n)},
                      coords={"archive": ("series", ["a"] * n), "options": ("series", ["x"] * n),
                              "s": ("series", [s] * n),
                              "Ga": ("series", [20.0] * n), "length": ("series", [200.0] * n),
                              "seed": ("series", seeds)})


def test_a_resumed_series_counts_the_stages_of_every_session():
    """The manifest times only the last attempt: a series resumed after 2 of 3 stages took
    400 s then, while its stages took 300 + 350 + 380 s and its spin-up 120 s."""
    ds = xr.Dataset({"stage_wall_time": ("Theta", [300.0, 350.0, 380.0])}, attrs={"spinup_wall_time": 120.0})
    assert sweep.thresholds.setup_wall_time({"wall_time": 400.0}, ds) == 120.0
    # in one go: everything beyond the stages (bed building and spin-up) is the setup
    assert sweep.thresholds.setup_wall_time({"wall_time": 1200.0}, ds) == pytest.approx(170.0)
    assert np.isnan(sweep.thresholds.setup_wall_time({"wall_time": None}, ds.assign_attrs(spinup_wall_time=np.nan)))


def test_conditions_combine_seeds_into_mean_and_spread():
    both = xr.concat([_series([0.06, 0.04, np.nan], [1, 0, 2]), _series([0.07], [0], s=10.0)], "series")
    cond = sweep.threshold_conditions(both)
    assert cond.sizes["condition"] == 2
    a = cond.isel(condition=0)
    assert int(a.n_seeds) == 2  # the series without a threshold is not a seed of the mean
    assert float(a.theta_rt) == pytest.approx(0.05)
    assert float(a.spread) == pytest.approx(np.std([0.06, 0.04], ddof=1) / 0.05)
    assert float(a.ratio) == pytest.approx(1.0)
    assert float(a.wall_time) == 300.0
    assert a.seeds.item() == "0.0400 0.0600 nan"  # in seed order
    b = cond.isel(condition=1)
    assert int(b.n_seeds) == 1 and np.isnan(float(b.spread)) and float(b.theta_rt) == 0.07


def test_conditions_set_the_seeds_fit_errors_beside_their_spread():
    """Two seeds 0.0325 +- 0.0005 and 0.0429 +- 0.0004 (s = 10, Ga = 50 of the campaign):
    fit errors of 1.3 % against a spread of 19.5 %, so neither interval covers the other seed."""
    both = _series([0.0325, 0.0429], [0, 1]).assign(theta_rt_std=("series", [0.0005, 0.0004]))
    c = sweep.threshold_conditions(both).isel(condition=0)
    assert float(c.fit_error) == pytest.approx(np.sqrt(((0.0005 / 0.0325) ** 2 + (0.0004 / 0.0429) ** 2) / 2))
    assert float(c.spread) == pytest.approx(0.195, abs=5e-4) and float(c.spread) > 10 * float(c.fit_error)
    # a seed without a threshold has no fit error either; without theta_rt_std there is none
    one = _series([0.07, np.nan], [0, 1]).assign(theta_rt_std=("series", [0.0014, np.nan]))
    assert float(sweep.threshold_conditions(one).fit_error[0]) == pytest.approx(0.02)
    assert np.isnan(float(sweep.threshold_conditions(_series([0.07], [0])).fit_error[0]))


def test_two_configs_at_one_point_are_two_conditions():
    """Runs that differ in their options (two restitutions in one archive) are not seeds of
    one condition."""
    both = xr.concat([_series([0.07], [0]), _series([0.08], [0]).assign_coords(options=("series", ["y"]))],
                     "series")
    cond = sweep.threshold_conditions(both)
    assert cond.sizes["condition"] == 2 and cond.n_seeds.values.tolist() == [1, 1]


def test_bad_input_is_refused(tmp_path):
    with pytest.raises(sweep.ArchiveError, match="at least one archive"):
        sweep.cessation_thresholds()
    with pytest.raises(sweep.ArchiveError):
        sweep.cessation_thresholds(tmp_path / "none")
    other = tmp_path / "other"
    other.mkdir()
    man = json.loads((ARCHIVE / "manifest.json").read_text())
    for e in man["runs"].values():
        e["spec"]["task"] = "dem.run"
    (other / "manifest.json").write_text(json.dumps(man))
    with pytest.raises(sweep.ArchiveError, match="no finished dem.cessation run"):
        sweep.cessation_thresholds(other)
    with pytest.raises(ValueError, match="cessation_thresholds"):
        sweep.threshold_conditions(xr.Dataset({"theta_rt": ("series", [0.1])}))


def test_cli_prints_the_condition_table(capsys, tmp_path):
    copy = tmp_path / ARCHIVE.name
    shutil.copytree(ARCHIVE, copy, ignore=shutil.ignore_patterns(".*"))
    assert main(["archive", str(copy), "--thresholds"]) in (0, None)
    out = capsys.readouterr().out
    table = sweep.cessation_thresholds(copy)
    for v in table.theta_rt.values:
        assert f"{v:.4f}" in out
    assert "spread" in out.splitlines()[0] and " - " in out  # one seed: no spread


def test_cli_prints_one_table_of_several_archives(capsys, tmp_path):
    a, b = tmp_path / "first", tmp_path / "second"
    for copy in (a, b):
        shutil.copytree(ARCHIVE, copy, ignore=shutil.ignore_patterns(".*"))
    assert main(["archive", str(a), str(b), "--thresholds"]) in (0, None)
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].split()[0] == "archive" and "options" not in lines[0]  # one config per archive
    rows = sweep.threshold_conditions(sweep.cessation_thresholds(a)).sizes["condition"]
    assert [ln.split()[0] for ln in lines[2:]] == ["first"] * rows + ["second"] * rows
    assert main(["archive", str(a), str(b)]) == 2  # several archives only with --thresholds
    assert "several archives only with --thresholds" in capsys.readouterr().err


def test_summaries_reproduce_the_bundled_files(tmp_path):
    """write_series_summaries on the committed archive gives the bundled summaries of
    datasets/simulated_thresholds, attributes included (but the date in history).  Values to
    1e-12: the fits' standard errors differ in the last digits between numpy releases."""
    written = sweep.write_series_summaries(ARCHIVE, tmp_path)
    table = sweep.cessation_thresholds(ARCHIVE)
    assert len(written) == table.sizes["series"] == 2
    bundled = Path(__file__).resolve().parents[1] / "datasets" / "simulated_thresholds"
    for path in written:
        with xr.open_dataset(path) as new, xr.open_dataset(bundled / path.name) as old:
            assert set(new.data_vars) == set(old.data_vars)
            xr.testing.assert_allclose(new, old, rtol=1e-12, atol=0)
            for name in new.variables:
                assert new[name].attrs == old[name].attrs, name
            assert set(new.attrs) == set(old.attrs)
            for k in set(new.attrs) - {"history"}:
                assert np.array_equal(new.attrs[k], old.attrs[k]), k
            assert "write_series_summaries" in new.attrs["history"]
            row = table.sel(series=(table.s == new.attrs["s"]) & (table.Ga == new.attrs["Ga"]))
            assert float(new.theta_rt) == float(row.theta_rt.item())


def test_two_runs_at_one_point_get_their_keys_in_the_name(tmp_path):
    """Two configs of one archive at the same (s, Ga, length, seed), e.g. two restitutions:
    each summary keeps its own file, named with the run key."""
    copy = tmp_path / "pair"
    shutil.copytree(ARCHIVE, copy, ignore=shutil.ignore_patterns(".*"))
    man = json.loads((copy / "manifest.json").read_text())
    (k0, e0), (k1, e1) = man["runs"].items()
    e1["spec"]["point"] = dict(e0["spec"]["point"])  # the second run at the first one's point
    (copy / "manifest.json").write_text(json.dumps(man))
    names = sorted(p.name for p in sweep.write_series_summaries(copy, tmp_path / "out"))
    stem = "pair_s{s:g}_Ga{Ga:g}_L{length:g}_seed{seed}".format(**e0["spec"]["point"])
    assert names == sorted([f"{stem}_{k0}.nc", f"{stem}_{k1}.nc"])
