"""``sedxr simulate``, ``sedxr sweep``, ``sedxr archive`` and the example configs."""

import json
import textwrap
from pathlib import Path

import pytest
import xarray as xr

import sedxr
from sedxr import sweep
from sedxr.cli import build_parser
from sedxr.io import write_netcdf
from sedxr.sweep.driver import start_client
from sedxr.testing import assert_cf_compliant

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"

SIMULATE = textwrap.dedent("""
    [scene]
    s = 2.65
    Ga = 20
    Theta = 0.2
    length = 8.0
    layers = 2

    [run]
    duration = 1.0
    sample_every = 0.5
""")

SWEEP = textwrap.dedent("""
    [sweep]
    archive = "arch"

    [scene]
    length = 8.0
    layers = 2

    [run]
    duration = 1.0
    sample_every = 0.5

    [[grid]]
    s = [2.65]
    Ga = [20.0]
    Theta = [0.1, 0.2]

    [[grid]]                # explicit drag is unstable at this stress: the run fails
    s = [2.65]
    Ga = [20.0]
    Theta = [1e4]
""")


def cli(*argv):
    args = build_parser().parse_args([str(a) for a in argv])
    return args.func(args)


@pytest.fixture(scope="module")
def address():
    client, close = start_client(None, None, 2)
    yield client.scheduler.address
    close()


def test_simulate_writes_one_run(tmp_path, capsys, monkeypatch):
    cfg = tmp_path / "bed.toml"
    cfg.write_text(SIMULATE)
    out = tmp_path / "out.nc"
    cli("simulate", cfg, "--out", out, "--no-progress")
    assert f"wrote {out} (time: 2, z: " in capsys.readouterr().out
    with xr.open_dataset(out) as ds:
        assert ds.rho.dims == ("time", "z") and ds.M.dims == ("time",)
        assert (float(ds.s), float(ds.Ga), float(ds.Theta)) == (2.65, 20.0, 0.2)
        stored = json.loads(ds.attrs["sedxr_config"])
    assert stored["task"] == "dem.run" and stored["options"]["scene"]["Ga"] == 20.0
    assert stored["options"]["params"]["e"] == 0.9
    assert_cf_compliant(out)
    # in SI for quartz in water with the run's s and Ga: d^3 = Ga^2 nu^2/((s-1) g)
    env = sedxr.Environment(d=(20.0**2 * 1e-12 / (1.65 * 9.81)) ** (1 / 3), rho_p=2650.0, rho_f=1000.0, nu=1e-6,
                            g=9.81)
    with xr.open_dataset(out) as ds:
        physical = ds.sed.to_physical(env)
    assert physical.time.attrs["units"] == "s" and physical.Q.attrs["units"] == "kg m-1 s-1"
    pytest.importorskip("pint_xarray")
    import cf_xarray.units  # noqa: F401  (CF unit strings for pint-xarray)

    assert physical.pint.quantify().Q.pint.units == cf_xarray.units.units("kg m-1 s-1")
    # without --out and [simulate] output: CONFIG's name in the current folder
    monkeypatch.chdir(tmp_path)
    cli("simulate", cfg, "--no-progress")
    assert (tmp_path / "bed.nc").exists()


@pytest.mark.parametrize("text, expected", [
    (SIMULATE.replace("Theta = 0.2", ""), r"sedxr.dem.sediment_bed needs Theta: give it in \[scene\]"),
    (SIMULATE + "[grid]\nTheta = [0.1]\n", r"\[grid\] is not allowed in a simulate config"),
    (SIMULATE.replace("layers = 2", "layers = 0"), r"\[scene\] layers = 0 is invalid: valid values are "
                                                  r"integers >= 2"),
    (SIMULATE + "[simulate]\nout = 'x.nc'\n",
     r"\[simulate\] key 'out' is unknown: valid keys are output, task"),
    ("[scene\n", r"not valid TOML"),
])
def test_simulate_config_errors(tmp_path, text, expected):
    cfg = tmp_path / "bad.toml"
    cfg.write_text(text)
    with pytest.raises(sweep.ConfigError, match=expected):
        cli("simulate", cfg, "--out", tmp_path / "x.nc", "--no-progress")
    assert not (tmp_path / "x.nc").exists()


def test_sweep_and_archive_commands(tmp_path, capsys, address):
    cfg = tmp_path / "sweep.toml"
    cfg.write_text(SWEEP)
    with pytest.raises(SystemExit) as exit_:
        cli("sweep", cfg, "--address", address, "--no-progress")
    assert exit_.value.code == 1  # one run failed
    out = capsys.readouterr().out
    assert f"sweep archive {tmp_path / 'arch'}: 2/3 done, 1 failed" in out
    assert "ValueError: parameter dt_fraction=0.02 is invalid" in out
    cli("archive", tmp_path / "arch")
    out = capsys.readouterr().out
    assert "3 total, 2 done, 0 running, 1 failed, 0 pending" in out
    assert "Theta    (3): 0.1, 0.2, 10000" in out and "failed runs:" in out
    cli("archive", tmp_path / "arch", "--json")
    assert json.loads(capsys.readouterr().out) == {"pending": 0, "running": 0, "done": 2, "failed": 1,
                                                   "total": 3, "lost": 0, "active": False}
    # resume without retrying the failure: nothing runs
    with pytest.raises(SystemExit):
        cli("sweep", cfg, "--address", address, "--no-progress", "--skip-failed")
    assert "ran 0, skipped 2 finished" in capsys.readouterr().out
    # a changed config needs --extend; --archive overrides the config's folder
    cfg.write_text(SWEEP.replace("[0.1, 0.2]", "[0.1, 0.3]"))
    with pytest.raises(sweep.ArchiveError, match=r"different config[\s\S]*--extend"):
        cli("sweep", cfg, "--address", address, "--no-progress", "--archive", tmp_path / "arch")
    with pytest.raises(SystemExit):  # the 1e4 run is retried and fails again
        cli("sweep", cfg, "--address", address, "--no-progress", "--extend")
    assert "2/3 done, 1 failed, 0 pending; ran 2, skipped 1 finished" in capsys.readouterr().out
    assert sweep.counts(tmp_path / "arch") == {"pending": 0, "running": 0, "done": 3, "failed": 1,
                                               "total": 4, "lost": 0, "active": False}
    # a run file and the combined archive (written with sedxr.io.write_netcdf) are CF-compliant
    assert_cf_compliant(sorted((tmp_path / "arch").glob("run_*.nc"))[0])
    combined = write_netcdf(sweep.open_archive(tmp_path / "arch", join="outer"), tmp_path / "combined.nc")
    assert_cf_compliant(combined)
    with xr.open_dataset(combined) as back:
        assert "sedxr.sweep.open_archive: 3 runs" in back.attrs["history"]


@pytest.mark.parametrize("path", sorted(EXAMPLES.glob("*.toml")), ids=lambda p: p.name)
def test_examples_are_valid_configs(path):
    text = path.read_text()
    if "[simulate]" in text:
        cfg = sweep.validate_simulate_config(path)
        assert cfg["output"] == str(EXAMPLES / "simulate_bedload.nc")
        assert cfg["options"]["scene"]["s"] == 2.65
    else:
        runs = sweep.plan(path)
        assert runs and len({r["key"] for r in runs}) == len(runs)  # one series is a valid sweep (restitution)
    # every setting carries a comment (the examples are the format's documentation)
    assert text.count("#") >= 8
