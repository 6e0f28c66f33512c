"""sedxr.sweep: manifest, resume, killed driver and worker, open_archive, config validation.

The runs are real engine runs of a tiny bed (8 d long, one glued and one free row: 15
grains, about 0.5 s each), so the whole module takes well under a minute on two cores.
One LocalCluster (two single-threaded worker processes) serves the module.
"""

import hashlib
import json
import os
import shutil
import signal
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from sedxr import dem, sweep
from sedxr.sweep import driver, tasks, worker
from sedxr.sweep.archive import driver_active, lock


def config(thetas=(0.1, 0.2), Ga=(20.0,), duration=1.0, extra_grid=None):
    cfg = {"scene": {"length": 8.0, "layers": 2, "seed": 0},
           "run": {"duration": duration, "sample_every": 0.5},
           "grid": {"s": [2.65], "Ga": list(Ga), "Theta": list(thetas)}}
    if extra_grid is not None:
        cfg["grid"] = [cfg["grid"], extra_grid]
    return cfg


def sha(path):
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def snapshot(archive):
    """name -> (mtime_ns, inode, sha256) of every run file."""
    return {f.name: (f.stat().st_mtime_ns, f.stat().st_ino, sha(f)) for f in Path(archive).glob("run_*.nc")}


def manifest(archive):
    return json.loads((Path(archive) / sweep.MANIFEST).read_text())


@pytest.fixture(scope="module")
def client():
    c, close = driver.start_client(None, None, 2)
    yield c
    close()


def test_default_cluster_workers_are_single_threaded_processes(client):
    def threads():
        import numba

        return os.getpid(), numba.get_num_threads(), os.environ.get("NUMBA_NUM_THREADS")

    info = client.run(threads)
    assert len(info) == 2 and len({pid for pid, _, _ in info.values()}) == 2
    assert all(pid != os.getpid() for pid, _, _ in info.values())
    assert {(n, env) for _, n, env in info.values()} == {(1, "1")}
    assert set(client.nthreads().values()) == {1}


# the (2.65, 20, 1e4) point fails in the builder: explicit drag is unstable at that stress
FAILING = {"s": [2.65], "Ga": [20.0], "Theta": [1.0e4]}


@pytest.fixture(scope="module")
def finished(client, tmp_path_factory):
    """An archive of 4 finished runs over (Ga, Theta) and one failed run."""
    archive = tmp_path_factory.mktemp("sweep") / "archive"
    cfg = config(thetas=(0.1, 0.2), Ga=(10.0, 20.0), extra_grid=FAILING)
    report = sweep.run(cfg, archive, client=client, progress=False)
    return archive, cfg, report


def test_manifest_records_config_specs_files_and_failures(finished):
    archive, cfg, report = finished
    assert (report.total, report.done, report.failed, report.ran, report.skipped) == (5, 4, 1, 5, 0)
    man = manifest(archive)
    assert man["format"] == "sedxr.sweep archive"
    assert man["configs"] == [json.loads(json.dumps(sweep.validate_config(cfg)))]
    assert man["grid_keys"] == ["s", "Ga", "Theta"]
    assert len(man["runs"]) == 5
    for key, entry in man["runs"].items():
        spec = entry["spec"]
        # the key is the SHA-256 of the canonical spec, computed here independently
        canon = json.dumps(spec, sort_keys=True, separators=(",", ":"))
        assert key == hashlib.sha256(canon.encode()).hexdigest()[:12]
        p = spec["point"]
        assert entry["file"] == f"run_s{p['s']:.6g}_Ga{p['Ga']:.6g}_Theta{p['Theta']:.6g}_{key}.nc"
        assert spec["task"] == "dem.run" and spec["options"]["scene"]["length"] == 8.0
        assert spec["options"]["params"]["kn"] == 5000.0  # complete Params, defaults filled in
        if p["Theta"] == 1.0e4:
            assert entry["status"] == "failed"
            assert entry["error"]["type"] == "ValueError"
            assert "dt_fraction" in entry["error"]["message"] and "unstable" in entry["error"]["message"]
            assert entry["error"]["traceback"][0].startswith("Traceback")
            assert not (archive / entry["file"]).exists()
            continue
        f = archive / entry["file"]
        assert entry["status"] == "done" and entry["attempts"] == 1
        assert entry["size"] == f.stat().st_size and entry["sha256"] == sha(f)
        assert 0.0 < entry["wall_time"] < 60.0 and entry["worker"].startswith("tcp://")
        with xr.open_dataset(f) as ds:
            assert ds.attrs["sedxr_sweep_key"] == key and ds.attrs["sedxr_sweep_spec"] == canon
            assert float(ds.Theta) == p["Theta"] and float(ds.Ga) == p["Ga"]
    assert man["sessions"][-1]["outcome"] == "finished" and man["sessions"][-1]["ended"]
    assert sweep.counts(archive) == {"pending": 0, "running": 0, "done": 4, "failed": 1, "total": 5,
                                     "lost": 0, "active": False}
    assert list((archive / ".tmp").iterdir()) == []
    assert "failed" in str(report) and "dt_fraction" in report.failures[
        next(e["file"] for e in man["runs"].values() if e["status"] == "failed")]


def test_describe_lists_counts_grid_and_failures(finished):
    archive, _, _ = finished
    text = sweep.describe(archive)
    assert "5 total, 4 done, 0 running, 1 failed, 0 pending" in text
    assert "Ga       (2): 10, 20" in text and "Theta    (3): 0.1, 0.2, 10000" in text
    assert "ValueError: parameter dt_fraction=0.02 is invalid" in text


def test_rerun_of_same_config_changes_nothing(finished, client):
    archive, cfg, _ = finished
    before, man_before = snapshot(archive), manifest(archive)
    report = sweep.run(cfg, archive, client=client, progress=False, retry_failed=False)
    assert (report.ran, report.skipped, report.done, report.failed) == (0, 4, 4, 1)
    assert snapshot(archive) == before
    man = manifest(archive)
    assert man["runs"] == man_before["runs"] and len(man["sessions"]) == len(man_before["sessions"]) + 1


def test_open_archive_combines_by_coordinates(finished):
    archive, _, _ = finished
    ds = sweep.open_archive(archive)
    assert ds.rho.dims == ("s", "Ga", "Theta", "time", "z")
    assert ds.M.dims == ("s", "Ga", "Theta", "time")
    assert ds.vx_pdf.dims == ("s", "Ga", "Theta", "time", "vx_bin")
    assert ds.Theta.values.tolist() == [0.1, 0.2, 1.0e4] and ds.Ga.values.tolist() == [10.0, 20.0]
    assert ds.rho.chunks is not None  # lazy, dask-backed
    man = manifest(archive)
    for entry in man["runs"].values():
        p = entry["spec"]["point"]
        sel = ds.sel(p)
        assert str(sel.run_status.values) == entry["status"]
        if entry["status"] == "done":
            with xr.open_dataset(archive / entry["file"]) as one:
                np.testing.assert_array_equal(sel.rho.values, one.rho.values)
                np.testing.assert_array_equal(sel.M.values, one.M.values)
            assert str(sel.run_file.values) == entry["file"] and float(sel.wall_time) == entry["wall_time"]
        else:
            assert bool(np.isnan(sel.rho).all()) and str(sel.run_file.values) == ""
    # (Ga = 10, Theta = 1e4) was never asked for: NaN, status "not_asked"
    assert str(ds.run_status.sel(Ga=10.0, Theta=1e4).item()) == "not_asked"
    assert bool(np.isnan(ds.M.sel(Ga=10.0, Theta=1e4)).all())
    ds.close()


def test_open_archive_names_foreign_and_corrupt_files(finished, tmp_path):
    src, _, _ = finished
    archive = tmp_path / "copy"
    shutil.copytree(src, archive)
    done = sorted(e["file"] for e in manifest(archive)["runs"].values() if e["status"] == "done")
    # a foreign file: not described by the manifest
    xr.Dataset({"a": ("x", [1.0])}).to_netcdf(archive / "other.nc")
    with pytest.raises(sweep.ArchiveError, match=r"other\.nc is a foreign file"):
        sweep.open_archive(archive)
    (archive / "other.nc").unlink()
    # a damaged header, size unchanged: the file does not open
    target = archive / done[0]
    data = bytearray(target.read_bytes())
    good = bytes(data)
    data[:64] = b"\x00" * 64
    target.write_bytes(bytes(data))
    with pytest.raises(sweep.ArchiveError, match=rf"cannot open .*{done[0]}: it is corrupt"):
        sweep.open_archive(archive, verify="size")  # the default checksum sees it first
    # damage in the middle: only the checksum sees it
    data = bytearray(good)
    data[len(data) // 2] ^= 0xFF
    target.write_bytes(bytes(data))
    with pytest.raises(sweep.ArchiveError, match=rf"{done[0]} is corrupt: its SHA-256"):
        sweep.open_archive(archive, verify="checksum")
    # truncated: the size differs from the manifest's
    target.write_bytes(good[: len(good) // 2])
    with pytest.raises(sweep.ArchiveError, match=rf"{done[0]} is corrupt: \d+ bytes, the manifest records"):
        sweep.open_archive(archive)
    # a valid NetCDF file without sedxr attributes under a run's name
    xr.Dataset({"a": ("x", [1.0])}).to_netcdf(target)
    with pytest.raises(sweep.ArchiveError, match=rf"{done[0]} has no sedxr sweep attributes"):
        sweep.open_archive(archive, verify="none")
    with pytest.raises(sweep.ArchiveError, match="no manifest.json"):
        sweep.open_archive(tmp_path)


def test_different_config_is_refused_and_extend_adds_runs(finished, client, tmp_path):
    src, cfg, _ = finished
    archive = tmp_path / "copy"
    shutil.copytree(src, archive)
    before, man_before = snapshot(archive), (archive / sweep.MANIFEST).read_bytes()
    other = config(thetas=(0.3,), duration=1.5)
    with pytest.raises(sweep.ArchiveError, match=r"different config:[\s\S]*run\.duration: archive 1\.0, "
                                                 r"config 1\.5[\s\S]*extend=True"):
        sweep.run(other, archive, client=client, progress=False)
    assert (archive / sweep.MANIFEST).read_bytes() == man_before
    report = sweep.run(other, archive, client=client, progress=False, extend=True)
    assert (report.total, report.done, report.ran) == (1, 1, 1)
    after = snapshot(archive)
    assert {k: after[k] for k in before} == before and len(after) == len(before) + 1
    man = manifest(archive)
    assert len(man["configs"]) == 2 and len(man["runs"]) == 6
    # both configs are now accepted without extend; nothing reruns
    assert sweep.run(cfg, archive, client=client, progress=False, retry_failed=False).ran == 0
    # the new run samples to t = 1.5: exact alignment refuses, outer alignment pads with NaN
    with pytest.raises(sweep.ArchiveError,
                       match=r"runs differ in their 'time' coordinate[\s\S]*join='outer'"):
        sweep.open_archive(archive)
    ds = sweep.open_archive(archive, join="outer")
    assert ds.sizes["time"] == 3 and ds.Theta.values.tolist() == [0.1, 0.2, 0.3, 1.0e4]
    assert bool(np.isnan(ds.M.sel(Ga=20.0, Theta=0.1).isel(time=2)))
    assert bool(np.isfinite(ds.M.sel(Ga=20.0, Theta=0.3)).all())
    ds.close()


def test_resume_reruns_missing_partial_corrupt_and_adopts_unrecorded(client, tmp_path):
    archive = tmp_path / "archive"
    cfg = config(thetas=(0.1, 0.2, 0.3))
    sweep.run(cfg, archive, client=client, progress=False)
    man = manifest(archive)
    by_theta = {e["spec"]["point"]["Theta"]: (k, e) for k, e in man["runs"].items()}
    missing, corrupt, unrecorded = (archive / by_theta[t][1]["file"] for t in (0.1, 0.2, 0.3))
    missing.unlink()
    corrupt.write_bytes(corrupt.read_bytes()[:1000])  # truncated
    kept = snapshot(archive)[unrecorded.name]
    # a driver killed after the worker linked the file but before it recorded it
    entry = man["runs"][by_theta[0.3][0]]
    entry["status"] = "running"
    for k in ("size", "sha256"):
        entry.pop(k)
    (archive / sweep.MANIFEST).write_text(json.dumps(man))
    (archive / ".tmp" / "run_partial.0123.nc").write_bytes(b"CDF\x01 partial")  # a killed worker's write
    report = sweep.run(cfg, archive, client=client, progress=False)
    print(f"\nresume: {report}")
    assert report.recovered == {"partial": 1, "missing": 1, "corrupt": 1, "adopted": 1}
    assert (report.ran, report.skipped, report.done) == (2, 1, 3)
    assert snapshot(archive)[unrecorded.name] == kept
    man = manifest(archive)
    q = man["runs"][by_theta[0.2][0]]["quarantined"]
    assert len(q) == 1 and "bytes, the manifest records" in q[0]["reason"]
    assert (archive / q[0]["file"]).stat().st_size == 1000
    assert man["runs"][by_theta[0.3][0]]["sha256"] == kept[2]
    assert list((archive / ".tmp").iterdir()) == []
    assert sorted(f.name for f in archive.glob("*.nc")) == sorted(e["file"] for e in man["runs"].values())


KILL_SCRIPT = textwrap.dedent("""
    import json, sys
    from sedxr import sweep
    if __name__ == "__main__":
        sweep.run(json.loads(sys.argv[2]), sys.argv[1], n_workers=1, progress=False, poll=0.05)
""")


def test_sigkill_of_the_sweep_process_then_resume(client, tmp_path):
    archive = tmp_path / "archive"
    cfg = config(thetas=(0.05, 0.1, 0.15, 0.2, 0.25, 0.3, 0.35, 0.4))
    script = tmp_path / "drive.py"
    script.write_text(KILL_SCRIPT)
    proc = subprocess.Popen([sys.executable, str(script), str(archive), json.dumps(cfg)],
                            start_new_session=True, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    deadline = time.monotonic() + 90
    n_done = 0
    while time.monotonic() < deadline and proc.poll() is None:
        if (archive / sweep.MANIFEST).exists():  # replaced atomically: always complete JSON
            n_done = sum(e["status"] == "done" for e in manifest(archive)["runs"].values())
            if n_done >= 2:
                break
        time.sleep(0.02)
    os.killpg(proc.pid, signal.SIGKILL)  # the driver, its scheduler, nanny and worker
    proc.wait(timeout=10)
    assert proc.returncode == -signal.SIGKILL, proc.stdout.read().decode()[-2000:]
    for _ in range(100):  # the whole group (scheduler, nanny, worker) is gone
        try:
            os.killpg(proc.pid, 0)
        except ProcessLookupError:
            break
        time.sleep(0.05)
    else:
        raise AssertionError("processes of the killed sweep are still alive")
    assert n_done >= 2, "the sweep did not finish two runs in time"
    finished_before = snapshot(archive)
    assert 2 <= len(finished_before) < 8, "all runs finished before the kill: nothing was interrupted"
    man = manifest(archive)
    assert man["sessions"][-1]["outcome"] is None  # the session did not end
    states = [e["status"] for e in man["runs"].values()]
    n = sweep.counts(archive)
    assert n["active"] is False and n["running"] == 0 and n["done"] == states.count("done")
    # an attempt is a run that started: queued runs that never ran have none (one worker: at
    # most the run it was executing when killed)
    assert all(e["attempts"] == 1 for e in man["runs"].values() if e["status"] == "done")
    assert sum(e["attempts"] for e in man["runs"].values() if e["status"] != "done") <= 1
    # rerun on the module's cluster
    report = sweep.run(cfg, archive, client=client, progress=False)
    print(f"\nkill test: killed after {n_done} recorded runs ({len(finished_before)} files, states "
          f"{ {s: states.count(s) for s in set(states)} }); rerun: {report}")
    assert (report.total, report.done, report.failed) == (8, 8, 0)
    assert report.skipped == len(finished_before) and report.ran == 8 - len(finished_before)
    files = sorted(f.name for f in archive.glob("run_*.nc"))
    man = manifest(archive)
    assert files == sorted(e["file"] for e in man["runs"].values())  # every run exactly once
    assert sorted(e["attempts"] for e in man["runs"].values())[:7] == [1] * 7  # the killed one may have 2
    keys = [xr.open_dataset(archive / f).attrs["sedxr_sweep_key"] for f in files]
    assert sorted(keys) == sorted(man["runs"]) and len(set(keys)) == 8
    after = snapshot(archive)
    assert {k: after[k] for k in finished_before} == finished_before  # mtime, inode, checksum
    assert not [p for p in archive.rglob("*") if p.is_file() and p.parent.name == ".tmp"]
    ds = sweep.open_archive(archive, verify="checksum")
    assert bool(np.isfinite(ds.M).all()) and ds.sizes["Theta"] == 8
    ds.close()


def test_killed_worker_loses_only_its_run(client, tmp_path):
    archive = tmp_path / "archive"
    cfg = config(thetas=(0.1, 0.15, 0.2, 0.25, 0.3), duration=2.0)
    pids = client.run(os.getpid)
    killed = {}

    def kill_when_running():
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and not killed:
            try:
                executing = client.run(driver.worker_executing)
            except Exception:
                executing = {}
            busy = [w for w, keys in executing.items() if any(k.startswith("sedxr-run-") for k in keys)]
            if busy:
                key = executing[busy[0]][0]
                os.kill(pids[busy[0]], signal.SIGKILL)
                killed.update(key=key, worker=busy[0])
                return
            time.sleep(0.05)

    t = threading.Thread(target=kill_when_running)
    t.start()
    report = sweep.run(cfg, archive, client=client, progress=False)
    t.join()
    print(f"\nworker kill: killed {killed.get('worker')} while it ran {killed.get('key')}; {report}")
    assert killed, "no worker was seen executing a run"
    assert (report.total, report.done, report.failed) == (5, 5, 0)
    man = manifest(archive)
    assert sorted(f.name for f in archive.glob("*.nc")) == sorted(e["file"] for e in man["runs"].values())
    entry = man["runs"][killed["key"].removeprefix("sedxr-run-")]
    assert entry["status"] == "done" and entry["worker"] != killed["worker"]


def cessation_like(point, options):
    """A plug-in task shaped like a cessation series: one Dataset along Theta per (s, Ga)."""
    thetas = np.array(options["series"]["Theta"])
    keep = thetas[thetas >= options["series"]["stop"] * point["Ga"]]
    M = 10.0 * (keep - keep.min()) * point["s"]
    return xr.Dataset({"M": ("Theta", M, {"units": "1", "long_name": "load"})},
                      coords={"Theta": keep, "s": point["s"], "Ga": point["Ga"]})


def test_plugin_task_by_import_path_combines_along_its_own_dims(client, tmp_path):
    archive = tmp_path / "archive"
    cfg = {"sweep": {"task": "test_sweep:cessation_like"},
           "series": {"Theta": [0.3, 0.2, 0.1, 0.05], "stop": 0.005},
           "grid": {"s": [2.65, 1.1], "Ga": [20.0, 10.0]}}
    report = sweep.run(cfg, archive, client=client, progress=False)
    assert (report.done, report.failed) == (4, 0), report
    # series that stop at different stages are outer-joined along Theta by default
    ds = sweep.open_archive(archive)
    xr.testing.assert_identical(ds.M, sweep.open_archive(archive, join="outer").M)
    assert ds.M.dims == ("s", "Ga", "Theta")
    assert ds.Theta.values.tolist() == [0.05, 0.1, 0.2, 0.3]
    # Ga = 20 stops at Theta >= 0.1, Ga = 10 at Theta >= 0.05
    assert bool(np.isnan(ds.M.sel(Ga=20.0, Theta=0.05)).all())
    np.testing.assert_allclose(ds.M.sel(s=2.65, Ga=10.0).values, 10 * 2.65 * np.array([0, 0.05, 0.15, 0.25]))
    ds.close()


def test_builtin_cessation_task_runs_one_series_per_grid_point(client, tmp_path):
    cfg = {"sweep": {"task": "dem.cessation"},
           "scene": {"length": 8.0, "layers": 2, "seed": 0, "settle_time": 2.0},
           "cessation": {"thetas": [0.3, 0.2], "stage_duration": 5.0, "sample_every": 0.5},
           "grid": {"s": [2.65], "Ga": [10.0, 20.0]}}
    report = sweep.run(cfg, tmp_path / "a", client=client, progress=False)
    assert (report.done, report.failed) == (2, 0), report
    ds = sweep.open_archive(tmp_path / "a")
    assert {"Ga", "Theta", "stage_time"} <= set(ds.M_t.dims) and ds.sizes["Theta"] == 2
    direct = dem.cessation(dem.sediment_bed(2.65, 20.0, 0.3, length=8.0, layers=2, seed=0, settle_time=2.0),
                           [0.3, 0.2], stage_duration=5.0, sample_every=0.5, progress=False)
    np.testing.assert_array_equal(ds.M.sel(s=2.65, Ga=20.0, Theta=direct.Theta.values).values, direct.M.values)
    # the protocol's stop criterion travels with the archive, for ceased_stages
    assert ds.attrs["stop_ratio"] == direct.attrs["stop_ratio"] == 0.02
    with pytest.raises(sweep.ConfigError, match="Theta"):
        sweep.validate_config({**cfg, "grid": {"s": [2.65], "Ga": [20.0], "Theta": [0.1]}})
    with pytest.raises(sweep.ConfigError, match=r"\[cessation\] thetas"):
        sweep.validate_config({**cfg, "cessation": {**cfg["cessation"], "thetas": [0.1, 0.2]}})
    with pytest.raises(sweep.ConfigError, match="relax_fluid"):
        sweep.validate_config({**cfg, "cessation": {**cfg["cessation"], "relax_fluid": "yes"}})
    scaled = sweep.validate_config({**cfg, "cessation": {**cfg["cessation"], "relax_fluid": "scale"}})
    assert scaled["cessation"]["relax_fluid"] == "scale"


def test_stamp_refuses_outputs_inconsistent_with_the_grid_point():
    spec = {"task": "t", "point": {"s": 2.65, "Theta": 0.1}, "options": {}}
    with pytest.raises(ValueError, match="grid key 's' as a dimension"):
        worker.stamp(xr.Dataset(coords={"s": [2.65]}), spec, "k")
    with pytest.raises(ValueError, match=r"returned Theta = array\(0.2\) at the grid point Theta = 0.1"):
        worker.stamp(xr.Dataset(coords={"Theta": 0.2}), spec, "k")
    with pytest.raises(TypeError, match="not an xarray.Dataset"):
        worker.stamp(None, spec, "k")
    out = worker.stamp(xr.Dataset(coords={"Theta": 0.1}), spec, "k")
    assert float(out.s) == 2.65 and out.attrs["sedxr_sweep_key"] == "k"


def _with(cfg, section, key, value):
    cfg = json.loads(json.dumps(cfg))
    if key is None:
        cfg.pop(section)
    elif section == "grid" and isinstance(cfg["grid"], dict):
        cfg["grid"][key] = value
    else:
        cfg.setdefault(section, {})[key] = value
    return cfg


@pytest.mark.parametrize("section, key, value, expected", [
    ("grid", "Theta", [-0.1], r"\[grid\] Theta = -0.1 is invalid: valid range is \[0, inf\)"),
    ("grid", "s", [0.5, 2.65], r"\[grid\] s = 0.5 is invalid: valid range is \(1, inf\]"),
    ("grid", "Ga", ["20"],
     r"\[grid\] Ga = '20' is invalid: valid values are numbers in the range \(0, inf\)"),
    ("grid", "Theta", [0.1, 0.1],
     r"\[grid\] Theta = \[0.1, 0.1\] is invalid: valid values are lists without"),
    ("grid", "Theta", [], r"\[grid\] Theta = \[\] is invalid: valid values are non-empty lists"),
    ("grid", "kn", [5000.0],
     r"\[grid\] key 'kn' is not a parameter of sedxr.dem.sediment_bed: valid grid keys"),
    ("grid", "layers", [2.5], r"\[grid\] layers = 2.5 is invalid: valid values are integers >= 2"),
    ("scene", "layers", 1, r"\[scene\] layers = 1 is invalid: valid values are integers >= 2"),
    ("scene", "length", "long",
     r"\[scene\] length = 'long' is invalid: valid values are numbers in the range"),
    ("scene", "lenght", 8.0, r"\[scene\] key 'lenght' is not a parameter of sedxr.dem.sediment_bed"),
    ("scene", "Theta", 0.1, r"\[scene\] Theta = 0.1 is also a \[grid\] key"),
    ("scene", "builder", "pile", r"\[scene\] builder = 'pile' is invalid: valid values are 'sediment_bed'"),
    ("scene", "fluid", 1, r"\[scene\] fluid = 1 is invalid: valid values are true or false"),
    ("params", "dt_fraction", 0.5,
     r"\[params\] parameter dt_fraction=0.5 is invalid: valid range is \(0, 0.2\]"),
    ("params", "k_n", 1.0, r"\[params\] key 'k_n' is not a sedxr.dem.Params field"),
    ("run", "duration", 0.2, r"\[run\] duration = 0.2 is invalid: valid values are whole multiples of "
                             r"sample_every = 0.5"),
    # it was rounded to 301 windows (issue 13 item 10)
    ("run", "duration", 150.3, r"\[run\] duration = 150.3 is invalid: valid values are whole multiples of"),
    ("run", "sample_every", -1.0, r"\[run\] sample_every = -1.0 is invalid: valid range is \(0, inf\)"),
    ("run", "output", "x.nc", r"\[run\] output = 'x.nc' is not allowed: the sweep manages"),
    ("run", "hist_band", [1.0], r"\[run\] hist_band = \[1.0\] is invalid: valid values are \[low, high\]"),
    ("run", None, None, r"\[run\] is missing"),
    ("grid", None, None, r"\[grid\] is missing"),
    ("extra", "x", 1, r"unknown section \[extra\] for task dem.run"),
    ("sweep", "task", "nope", r"\[sweep\] task = 'nope' is invalid: valid values are a registered task"),
    ("sweep", "task", "no_such_module:f", r"\[sweep\] task = 'no_such_module:f' cannot be imported"),
    # it passed validation (issue 13 item 10)
    ("sweep", "task", "os:system", r"\[sweep\] task = 'os:system' is not a task function: valid tasks take "
                                   r"\(point, options\)"),
    ("sweep", "workers", 2, r"\[sweep\] key 'workers' is unknown: valid keys are task, archive"),
])
def test_config_errors_name_key_value_and_range(section, key, value, expected, tmp_path):
    bad = _with(config(), section, key, value)
    with pytest.raises(sweep.ConfigError, match=expected):
        sweep.run(bad, tmp_path / "archive", progress=False)
    assert not (tmp_path / "archive").exists()  # refused before anything was created


def test_grid_tables_must_share_keys_and_builder_needs_its_arguments():
    cfg = config()
    cfg["grid"] = [{"s": [2.65], "Ga": [20.0], "Theta": [0.1]}, {"s": [1.1], "Ga": [20.0]}]
    with pytest.raises(sweep.ConfigError, match=r"\[\[grid\]\] #2 has keys \['Ga', 's'\].*same keys"):
        sweep.validate_config(cfg)
    cfg = config()
    cfg["grid"] = {"Theta": [0.1]}
    with pytest.raises(sweep.ConfigError, match=r"sedxr.dem.sediment_bed needs s, Ga: give them in "
                                                r"\[scene\] or \[grid\]"):
        sweep.validate_config(cfg)


def test_plan_is_deterministic_and_normalises_numbers():
    a = sweep.plan(config(thetas=(0.1, 0.2)))
    cfg = config(thetas=(0.1, 0.2))
    cfg["grid"]["s"] = [2.65]
    cfg["grid"]["Ga"] = [20]  # an integer Ga is the same run as 20.0
    cfg["scene"]["length"] = 8
    b = sweep.plan(cfg)
    assert [p["key"] for p in a] == [p["key"] for p in b] and len({p["key"] for p in a}) == 2
    assert a[0]["file"].startswith("run_s2.65_Ga20_Theta0.1_")
    c = sweep.plan(config(thetas=(0.1, 0.2), duration=1.5))
    assert not {p["key"] for p in a} & {p["key"] for p in c}
    # a union of grids with an overlap plans each run once
    cfg = config(thetas=(0.1, 0.2), extra_grid={"s": [2.65], "Ga": [20.0], "Theta": [0.2, 0.3]})
    assert [p["spec"]["point"]["Theta"] for p in sweep.plan(cfg)] == [0.1, 0.2, 0.3]


def test_params_added_later_leave_the_run_keys_of_older_archives_unchanged():
    """The examples/campaign_bedload archive was written before Params had absorb_height and
    absorb_rate: at their defaults they stay out of the spec, so its first run keeps its key;
    set, they enter the spec and make another run."""
    runs = sweep.plan(Path(__file__).parents[1] / "examples" / "campaign_bedload.toml")
    assert runs[0]["key"] == "3b9b8ab78875"  # the key recorded in the committed archive's manifest
    assert not set(dem.params.LATE_FIELDS) & set(runs[0]["spec"]["options"]["params"])
    cfg = config(thetas=(0.1,))
    plain = sweep.plan(cfg)[0]
    cfg["params"] = {"absorb_height": 2.5}
    damped = sweep.plan(cfg)[0]
    assert damped["spec"]["options"]["params"]["absorb_height"] == 2.5 and damped["key"] != plain["key"]
    cfg["params"] = {"absorb_height": 0.0, "absorb_rate": 100.0}   # the defaults: the plain run
    assert sweep.plan(cfg)[0]["key"] == plain["key"]


def test_a_second_driver_on_the_same_archive_is_refused(tmp_path):
    archive = tmp_path / "archive"
    archive.mkdir()
    with lock(archive):
        assert driver_active(archive)
        with pytest.raises(sweep.ArchiveError, match=r"in use by another sweep \(pid \d+"):
            sweep.run(config(), archive, progress=False)
    assert not driver_active(archive)


def test_a_folder_with_netcdf_files_but_no_manifest_is_refused(tmp_path):
    xr.Dataset({"a": ("x", [1.0])}).to_netcdf(tmp_path / "mine.nc")
    with pytest.raises(sweep.ArchiveError, match="holds NetCDF files but no manifest.json"):
        sweep.run(config(), tmp_path, progress=False)


def test_a_manifest_with_an_unknown_run_status_is_refused(finished, tmp_path):
    archive, _, _ = finished
    copy = tmp_path / "archive"
    shutil.copytree(archive, copy)
    man = manifest(copy)
    key = next(iter(man["runs"]))
    man["runs"][key]["status"] = "finished"
    (copy / sweep.MANIFEST).write_text(json.dumps(man))
    with pytest.raises(sweep.ArchiveError, match=f"run {key} has the status 'finished'; valid statuses are pending"):
        sweep.counts(copy)


def test_a_worker_never_overwrites_a_finished_file(tmp_path):
    """Two workers finishing the same run (e.g. one left over from a killed driver): the
    second keeps the first one's file; a foreign file under the name makes the run fail."""
    (tmp_path / ".tmp").mkdir()
    plan = sweep.plan({"sweep": {"task": "test_sweep:cessation_like"},
                       "series": {"Theta": [0.2, 0.1], "stop": 0.0}, "grid": {"s": [2.65], "Ga": [20.0]}})
    (p,) = plan
    first = worker.execute(cessation_like, p["spec"], p["key"], str(tmp_path), p["file"])
    assert first["status"] == "done" and first["note"] is None
    before = snapshot(tmp_path)
    time.sleep(0.01)
    second = worker.execute(cessation_like, p["spec"], p["key"], str(tmp_path), p["file"])
    assert second["status"] == "done" and "already present" in second["note"]
    assert second["sha256"] == first["sha256"] and snapshot(tmp_path) == before
    # something else under the run's name: the run fails and the file is left alone
    foreign = tmp_path / p["file"]
    foreign.unlink()
    xr.Dataset({"a": ("x", [1.0])}).to_netcdf(foreign)
    kept = snapshot(tmp_path)
    third = worker.execute(cessation_like, p["spec"], p["key"], str(tmp_path), p["file"])
    assert third["status"] == "failed" and "is not a valid result of this run" in third["error"]["message"]
    assert snapshot(tmp_path) == kept and list((tmp_path / ".tmp").iterdir()) == []


def test_cessation_task_starts_from_a_saved_scene(client, tmp_path):
    bed = dem.sediment_bed(2.65, 20.0, 0.3, length=8.0, layers=2, seed=0, settle_time=2.0)
    bed.save(tmp_path / "bed_s2.65_Ga20.npz")
    ces = {"thetas": [0.3, 0.2], "stage_duration": 5.0, "sample_every": 0.5,
           "start": str(tmp_path / "bed_s{s:g}_Ga{Ga:g}.npz")}
    cfg = {"sweep": {"task": "dem.cessation"}, "cessation": ces, "grid": {"s": [2.65], "Ga": [20.0]}}
    report = sweep.run(cfg, tmp_path / "a", client=client, progress=False)
    assert (report.done, report.failed) == (1, 0), report
    ds = sweep.open_archive(tmp_path / "a")
    direct = dem.cessation(dem.Scene.load(tmp_path / "bed_s2.65_Ga20.npz"), [0.3, 0.2], stage_duration=5.0,
                           sample_every=0.5, progress=False)
    np.testing.assert_array_equal(ds.M.sel(s=2.65, Ga=20.0, Theta=direct.Theta.values).values, direct.M.values)
    assert ds.stage_wall_time.dims == ("s", "Ga", "Theta") and bool((ds.stage_wall_time > 0).all())
    assert ds.stage_wall_time.attrs["units"] == "s"
    # the stages' CPU time reaches the threshold tables (one core's work, at most the wall time)
    table = sweep.cessation_thresholds(tmp_path / "a")
    cpu = float(table.stages_cpu_time[0])
    assert 0.0 < cpu <= float(ds.stage_wall_time.sum()) + 1e-3 and table.stages_cpu_time.attrs["units"] == "s"
    assert float(sweep.threshold_conditions(table).stages_cpu_time[0]) == cpu
    # a scene at another (s, Ga) than the point is refused, naming both
    with pytest.raises(ValueError, match=r"holds a scene at Ga = 20.0, the grid point has Ga = 10.0"):
        tasks.dem_cessation_task({"s": 2.65, "Ga": 10.0}, {"cessation": {**ces, "start": str(
            tmp_path / "bed_s2.65_Ga20.npz")}})
    with pytest.raises(FileNotFoundError, match="bed_s1.1_Ga20.npz for the grid point"):
        tasks.dem_cessation_task({"s": 1.1, "Ga": 20.0}, {"cessation": ces})
    for bad, message in ((str(tmp_path / "none.npz"), "does not exist"),
                         (str(tmp_path / "bed_{Theta}.npz"), r"placeholders are grid keys"),
                         (3, "paths of saved Scene files")):
        with pytest.raises(sweep.ConfigError, match=message):
            sweep.validate_config({**cfg, "cessation": {**ces, "start": bad}})
    with pytest.raises(sweep.ConfigError, match=r"start .* and \[scene\] .* exclude each other"):
        sweep.validate_config({**cfg, "scene": {"length": 8.0}})


def test_cessation_task_resumes_an_interrupted_series_from_its_checkpoint(tmp_path):
    """A run interrupted after two of its three stages continues from the checkpoint in
    sweep.checkpoint_folder() (the stages done are not run again) and equals the series
    run in one go; the folder is removed once the run's file is in the archive.  The kicked
    start at a spin-up Shields number of its own travels in the spec."""
    ces = {"thetas": [0.3, 0.2, 0.15], "stage_duration": 5.0, "sample_every": 0.5, "spinup": 1.0,
           "spinup_theta": 0.4, "kick": 2.0}
    cfg = {"sweep": {"task": "dem.cessation"}, "scene": {"length": 8.0, "layers": 2, "seed": 0, "settle_time": 2.0},
           "cessation": ces, "grid": {"s": [2.65], "Ga": [20.0]}}
    (p,) = sweep.plan(cfg)
    assert p["spec"]["options"]["cessation"]["kick"] == 2.0
    folder = tmp_path / ".checkpoints" / p["key"]
    assert sweep.checkpoint_folder() is None

    def bed():
        return dem.sediment_bed(2.65, 20.0, 0.3, length=8.0, layers=2, seed=0, settle_time=2.0)

    kw = {k: v for k, v in ces.items() if k != "thetas"}
    first_two = dem.cessation(bed(), ces["thetas"][:2], checkpoint=folder, progress=False, **kw)  # "interrupted"
    (tmp_path / ".tmp").mkdir()
    info = worker.execute(tasks.dem_cessation_task, p["spec"], p["key"], str(tmp_path), p["file"])
    assert info["status"] == "done", info
    assert not folder.exists()
    with xr.open_dataset(tmp_path / p["file"]) as ds:
        assert ds.sizes["Theta"] == 3 and ds.attrs["kick"] == 2.0 and ds.attrs["spinup_theta"] == 0.4
        np.testing.assert_array_equal(ds.stage_wall_time.values[:2], first_two.stage_wall_time.values)
        whole = dem.cessation(bed(), ces["thetas"], progress=False, **kw)
        np.testing.assert_array_equal(ds.M.values, whole.M.values)
    with pytest.raises(sweep.ConfigError, match=r"\[cessation\] kick = 'fast' is invalid: valid values are numbers"):
        sweep.validate_config({**cfg, "cessation": {**ces, "kick": "fast"}})
    with pytest.raises(sweep.ConfigError, match=r"spinup_theta = -1.0 is outside the valid range \(0, inf\)"):
        sweep.validate_config({**cfg, "cessation": {**ces, "spinup_theta": -1.0}})


def test_kick_launches_the_top_of_the_bed():
    sc = dem.sediment_bed(2.65, 20.0, 0.1, length=20.0, layers=4, seed=0, settle_time=2.0)
    dem.kick_surface(sc, 5.0)
    top = (~sc.glued) & (sc.z > sc.bed_top - 1.5)
    assert top.sum() >= 20 and np.all(sc.vx[top] == 5.0) and np.all(sc.vz[top] == 1.5)
    assert np.all(sc.vx[~top] == 0.0)
    with pytest.raises(ValueError, match="kick needs a bed with a surface"):
        dem.kick_surface(dem.Scene([1.0], [2.0], [1.0], length=10.0), 1.0)


def test_cessation_thetas_relative_to_the_model_threshold():
    """relative_to = "model": the stages are multiples of the model's threshold at each point,
    so one config spans conditions whose thresholds differ by orders of magnitude."""
    import sedxr

    ces = {"thetas": [3.0, 2.0], "stage_duration": 5.0, "sample_every": 0.5, "relative_to": "model",
           "spinup": 1.0, "spinup_theta": 4.0}
    cfg = {"sweep": {"task": "dem.cessation"}, "scene": {"length": 8.0, "layers": 2, "seed": 0, "settle_time": 2.0},
           "cessation": ces, "grid": {"s": [2.65], "Ga": [20.0]}}
    (p,) = sweep.plan(cfg)
    ds = tasks.dem_cessation_task(p["spec"]["point"], p["spec"]["options"])
    model = float(sedxr.rebound_threshold(2.65, 20.0, drag="sphere").theta_rt)
    np.testing.assert_allclose(ds.Theta.values, [3.0 * model, 2.0 * model], rtol=1e-12)
    assert ds.attrs["theta_rt_model"] == model and ds.attrs["spinup_theta"] == pytest.approx(4.0 * model)
    with pytest.raises(sweep.ConfigError, match=r"relative_to = 'paper' is invalid: valid values are \"model\""):
        sweep.validate_config({**cfg, "cessation": {**ces, "relative_to": "paper"}})
    with pytest.raises(sweep.ConfigError, match=r"needs s and Ga as grid keys"):
        sweep.validate_config({**cfg, "grid": {"s": [2.65]}, "scene": {**cfg["scene"], "Ga": 20.0}})


def test_fluid_interval_auto_takes_the_largest_stable_interval_at_each_point():
    from sedxr.dem.scene import stable_fluid_interval

    cfg = {"sweep": {"task": "dem.cessation"}, "scene": {"length": 8.0, "layers": 2, "seed": 0, "settle_time": 2.0},
           "params": {"fluid_interval": "auto"},
           "cessation": {"thetas": [0.35, 0.3], "stage_duration": 5.0, "sample_every": 0.5},
           "grid": {"s": [2.65], "Ga": [0.5, 20.0]}}
    plan = sweep.plan(cfg)
    assert all(p["spec"]["options"]["params"]["fluid_interval"] == "auto" for p in plan)
    got = {}
    for p in plan:
        ds = tasks.dem_cessation_task(p["spec"]["point"], p["spec"]["options"])
        got[p["spec"]["point"]["Ga"]] = ds.attrs["param_fluid_interval"]
    assert got == {0.5: 6, 20.0: 10}  # viscous drag is stiffer: a shorter interval
    assert stable_fluid_interval(dem.Params(), 2.65, 0.5, 0.35) == 6
    with pytest.raises(ValueError, match=r"dt_fraction=0.02 is invalid"):
        stable_fluid_interval(dem.Params(), 2000.0, 2.0, 0.04)  # even one step: reduce dt_fraction
    with pytest.raises(sweep.ConfigError, match=r"fluid_interval"):
        sweep.validate_config({**cfg, "params": {"fluid_interval": "fast"}})
