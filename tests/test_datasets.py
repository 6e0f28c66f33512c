"""Bundled measurement tables: provenance, unchanged numbers, derived variables.

Tolerances: the stored numbers are compared with relations that should hold exactly
up to floating-point rounding (a few operations, each within 0.5 ulp ~ 1.1e-16
relative), so ``rtol=1e-13`` leaves a margin of ~100x and still rejects any change of
an assumed property in its last stated digit (e.g. rho_f = 1.22 instead of 1.225
changes Theta by 0.4 %).  Relations between rounded table columns use the rounding
bound of those columns, computed per row.
"""

from __future__ import annotations

import csv
import hashlib
import shutil
import socket
import tomllib
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from sedxr import datasets
from sedxr.datasets import dataset_path, list_datasets, list_unbundled, load_dataset

NAMES = ["creyssels2009", "ho2011", "buffington_montgomery1997", "meyer_peter_muller1948"]
AEOLIAN = ["creyssels2009", "ho2011"]
SIMULATED = ["simulated_thresholds", "simulated_thresholds_all", "simulated_campaign"]
UNBUNDLED = [
    "yalin_karahan1979",
    "bagnold1937",
    "chepil1945",
    "carneiro2015",
    "recking2008",
    "lajeunesse2010",
    "aussillous2013",
]
SHARED = Path(__file__).resolve().parents[2] / "shared" / "data"
EXACT = 1e-13  # see the module docstring


def _manifest() -> dict:
    with open(dataset_path() / "manifest.toml", "rb") as f:
        return tomllib.load(f)


def _csv_rows(rel: str) -> list[dict[str, str]]:
    """The rows of a bundled CSV read with the csv module (independent of the loader)."""
    with open(dataset_path() / rel, encoding="utf-8-sig", newline="") as f:
        return list(csv.DictReader(line for line in f if not line.startswith("#")))


def test_list_datasets_names_and_descriptions():
    listed = list_datasets()
    assert list(listed) == NAMES + SIMULATED
    assert all(isinstance(d, str) and len(d) > 20 for d in listed.values())
    with_unbundled = list_datasets(include_unbundled=True)
    assert list(with_unbundled) == NAMES + SIMULATED + UNBUNDLED
    assert all(with_unbundled[n].startswith("NOT BUNDLED: ") for n in UNBUNDLED)


def test_unbundled_have_reasons():
    unbundled = list_unbundled()
    assert list(unbundled) == UNBUNDLED
    for entry in unbundled.values():
        assert "machine-readable" in entry["reason"]
    # Carneiro's single value is not bundled because d and the densities are not available
    assert "0.0049" in unbundled["carneiro2015"]["what"] and "0.0053" in unbundled["carneiro2015"]["what"]
    assert "Ga" in unbundled["carneiro2015"]["reason"]


def test_unknown_name_lists_valid_names():
    with pytest.raises(ValueError, match="unknown dataset name='nope'") as err:
        load_dataset("nope")
    for name in NAMES:
        assert name in str(err.value)
    with pytest.raises(ValueError, match="'bagnold1937' is not bundled: no public machine-readable copy"):
        load_dataset("bagnold1937")


@pytest.mark.parametrize("name", NAMES)
def test_files_match_manifest_checksums(name):
    entry = _manifest()["datasets"][name]
    for rel, sha in zip(entry["files"], entry["sha256"], strict=True):
        assert hashlib.sha256((dataset_path() / rel).read_bytes()).hexdigest() == sha


@pytest.mark.skipif(not SHARED.is_dir(), reason="the shared source data are not on this machine")
@pytest.mark.parametrize("name", NAMES)
def test_files_are_unchanged_copies_of_the_sources(name):
    for rel in _manifest()["datasets"][name]["files"]:
        assert (dataset_path() / rel).read_bytes() == (SHARED / rel).read_bytes()


def test_modified_file_is_refused(tmp_path, monkeypatch):
    copy = tmp_path / "datasets"
    shutil.copytree(dataset_path(), copy)
    target = copy / "ho2011" / "ho2011_transport.csv"
    target.write_text(target.read_text().replace("0.01755078125", "0.01755078126"))
    monkeypatch.setattr(datasets, "dataset_path", lambda: copy)
    with pytest.raises(OSError, match="sha256"):
        load_dataset("ho2011")


def test_table_variables_are_registered_with_the_same_meaning():
    """The registry holds one meaning per name (building it refuses a second row); the tables carry it."""
    from sedxr.conventions import REGISTRY

    for name in NAMES:
        ds = load_dataset(name)
        for var in ds.data_vars:
            assert ds[var].attrs.items() >= REGISTRY[var].attrs().items(), (name, var)


@pytest.mark.parametrize("name", NAMES)
def test_structure_units_and_provenance(name):
    ds = load_dataset(name)
    assert ds.sizes["sample"] > 0 and set(ds.dims) == {"sample"}
    for var in ["Theta", "s", "Ga", "d", "rho_p", "rho_f", "nu", "g", "source_row"]:
        assert var in ds, var
    for var in ds.variables:
        assert "units" in ds[var].attrs and "long_name" in ds[var].attrs, var
    for key in [
        "publication",
        "doi",
        "digitisation_repository",
        "digitisation_commit",
        "sha256",
        "assumptions",
        "caveats",
        "references",
        "history",
    ]:
        assert key in ds.attrs, key
    assert len(ds.attrs["digitisation_commit"]) == 40
    assert "Pähtz" in ds.attrs["references"]
    assert np.all(ds.s > 1.0) and np.all(ds.Ga > 0.0)


def test_assumed_properties_are_stated():
    for name in AEOLIAN:
        ds = load_dataset(name)
        assert "nu = 1.5e-05 m2 s-1" in ds.attrs["assumptions"]
        assert (
            "rho_f = 1.225" in ds.attrs["implied_properties"] and "g = 9.81" in ds.attrs["implied_properties"]
        )
        np.testing.assert_array_equal(ds.nu, 1.5e-5)
    for name in ["buffington_montgomery1997", "meyer_peter_muller1948"]:
        ds = load_dataset(name)
        assert "nu = 1e-06 m2 s-1" in ds.attrs["assumptions"] and "g = 9.81" in ds.attrs["assumptions"]
        np.testing.assert_array_equal(ds.rho_f, 1000.0)
    assert "rho_f = 1000.0" in load_dataset("buffington_montgomery1997").attrs["assumptions"]


@pytest.mark.parametrize("name", NAMES)
def test_s_and_Ga_from_the_properties(name):
    ds = load_dataset(name)
    s = ds.rho_p.values / ds.rho_f.values
    np.testing.assert_allclose(ds.s, s, rtol=EXACT)
    np.testing.assert_allclose(
        ds.Ga, np.sqrt((s - 1) * ds.g.values * ds.d.values**3) / ds.nu.values, rtol=EXACT
    )


@pytest.mark.parametrize("name", AEOLIAN)
def test_aeolian_shields_numbers_agree_with_u_star(name):
    """Theta = u*^2 rho_f/((rho_p - rho_f) g d) with rho_f = 1.225, g = 9.81: observed max
    relative difference 3.3e-16 (rounding only), asserted at 1e-13."""
    ds = load_dataset(name)
    factor = ds.rho_f / ((ds.rho_p - ds.rho_f) * ds.g * ds.d)
    for suffix in ["", "_lo", "_hi"]:
        np.testing.assert_allclose(ds["u_star" + suffix] ** 2 * factor, ds["Theta" + suffix], rtol=EXACT)


@pytest.mark.parametrize("name", AEOLIAN)
def test_aeolian_transport_rates_are_consistent(name):
    ds = load_dataset(name)
    scale = ds.d * np.sqrt((ds.s - 1) * ds.g * ds.d)  # = d sqrt((rho_p - rho_f) g d / rho_f)
    np.testing.assert_allclose(ds.Q_vol, ds.Q_mass / ds.rho_p, rtol=EXACT)
    for suffix in ["", "_lo", "_hi"]:
        np.testing.assert_allclose(ds["Q_vol" + suffix] / scale, ds["Q_star" + suffix], rtol=EXACT)
        assert ds["Q_star" + suffix].attrs["units"] == "1"
    assert np.all(ds.Q_star_lo < ds.Q_star) and np.all(ds.Q_star < ds.Q_star_hi)
    assert np.all(ds.Theta_lo < ds.Theta) and np.all(ds.Theta < ds.Theta_hi)


@pytest.mark.parametrize("name", AEOLIAN)
def test_aeolian_header_agrees_with_manifest(name):
    """The digitisation's own header gives d and rho_p; the manifest copies them."""
    entry = _manifest()["datasets"][name]
    header = (dataset_path() / entry["files"][0]).read_text().splitlines()[1]
    stated = dict(item.split("=") for item in header.lstrip("# ").split(", "))
    assert float(stated["grain_diameter_m"]) == entry["properties"]["d"]["value"]
    assert float(stated["sed_density_kgm3"]) == entry["properties"]["rho_p"]["value"]
    ds = load_dataset(name)
    np.testing.assert_allclose(ds.d * np.sqrt((ds.s - 1) * ds.g * ds.d), float(stated["Adi_Q"]), rtol=EXACT)


def test_aeolian_values_are_the_stored_numbers():
    ds = load_dataset("creyssels2009")
    rows = _csv_rows("creyssels2009/creyssels2009_transport.csv")
    np.testing.assert_array_equal(ds.Theta, [float(r["Shield"]) for r in rows])
    np.testing.assert_array_equal(ds.Q_star_hi, [float(r["Q_adi_hi"]) for r in rows])
    np.testing.assert_array_equal(ds.u_star, [float(r["Ustar_m_s"]) for r in rows])
    assert ds.sizes["sample"] == 6 and load_dataset("ho2011").sizes["sample"] == 5
    assert int((load_dataset("ho2011").Theta < 0.06).sum()) == 2


def test_buffington_montgomery_subset_and_methods():
    ds = load_dataset("buffington_montgomery1997")
    flume = ds.isel(sample=ds.setting == "flume")
    field = ds.isel(sample=ds.setting == "field")
    assert flume.sizes["sample"] == 305 and field.sizes["sample"] == 25
    count = lambda sub, m: int((sub.method == m).sum())  # noqa: E731
    assert (count(flume, "Reference"), count(flume, "Visual")) == (60, 245)
    assert (count(field, "Reference"), count(field, "Competence")) == (10, 15)
    reference = ds.isel(sample=ds.method == "Reference")
    assert reference.sizes["sample"] == 70
    assert "Reference" in ds.attrs["methods"] and "Visual" in ds.attrs["methods"]


@pytest.mark.parametrize(
    "setting, rel",
    [
        ("flume", "feehan2023_compilation/Shields_compilation_flume.csv"),
        ("field", "feehan2023_compilation/Shields_compilation_field.csv"),
    ],
)
def test_buffington_montgomery_values_are_the_stored_numbers(setting, rel):
    ds = load_dataset("buffington_montgomery1997")
    sub = ds.isel(sample=ds.setting == setting)
    rows = _csv_rows(rel)
    picked = [(i + 1, r) for i, r in enumerate(rows) if r["citation"].startswith("Buffington")]
    method_col = "observation method" if setting == "flume" else "Incipient Motion"
    np.testing.assert_array_equal(sub.source_row, [i for i, _ in picked])
    np.testing.assert_array_equal(sub.Theta, [float(r["Shields stress"]) for _, r in picked])
    np.testing.assert_array_equal(sub.d, [float(r["median grain size (m)"]) for _, r in picked])
    np.testing.assert_array_equal(sub.rho_p, [float(r["density (kg/m3)"]) for _, r in picked])
    np.testing.assert_array_equal(sub.h, [float(r["flow depth (m)"]) for _, r in picked])
    np.testing.assert_array_equal(sub.method, [r[method_col] for _, r in picked])


def test_meyer_peter_muller_table():
    ds = load_dataset("meyer_peter_muller1948")
    rows = _csv_rows("feehan2023_compilation/Meyer-Peter_Muller_1948_data.csv")
    assert ds.sizes["sample"] == 105 == len(rows)
    np.testing.assert_allclose(ds.d, [float(r["grain size (mm)"]) * 1e-3 for r in rows], rtol=EXACT)
    np.testing.assert_array_equal(
        ds.Q_star, [float(r["dimensionless bedload flux per unit width"]) for r in rows]
    )
    np.testing.assert_array_equal(ds.Theta, [float(r["Shields stress"]) for r in rows])
    assert ds.d.attrs["units"] == "m"


def test_meyer_peter_muller_reynolds_number_supports_the_assumed_viscosity():
    """Re = U R_h/nu, R_h = W h/(W + 2h), with nu = 1e-6: agreement within the rounding of the
    stored columns (U to 0.01 m/s, h and W to 1 mm, Re to 1), bounded per row to first order."""
    ds = load_dataset("meyer_peter_muller1948")
    U, h, W = ds.U.values, ds.h.values, ds.width.values
    predicted = U * (W * h / (W + 2 * h)) / ds.nu.values
    bound = 0.005 / U + (1 - 2 * h / (W + 2 * h)) * 0.0005 / h + (2 * h / (W + 2 * h)) * 0.0005 / W
    bound += 0.5 / ds.Re_flow.values
    assert np.all(np.abs(predicted / ds.Re_flow.values - 1) <= bound)


@pytest.mark.parametrize("name", NAMES)
def test_netcdf_round_trip(name, tmp_path):
    ds = load_dataset(name)
    path = tmp_path / f"{name}.nc"
    ds.to_netcdf(path)
    with xr.open_dataset(path) as back:
        xr.testing.assert_identical(back.load(), ds)


def test_loading_is_offline(monkeypatch):
    def refuse(*args, **kwargs):
        raise AssertionError("load_dataset tried to open a network connection")

    monkeypatch.setattr(socket.socket, "connect", refuse)
    monkeypatch.setattr(socket, "create_connection", refuse)
    datasets._manifest.cache_clear()
    for name in NAMES:
        load_dataset(name)


REPO = Path(__file__).resolve().parents[1]


@pytest.mark.skipif(not (REPO / "pyproject.toml").is_file(), reason="not running from a source checkout")
def test_pyproject_installs_the_tables():
    """A non-editable ``pip install .`` finds the tables only if pyproject.toml installs the
    top-level datasets/ folder as the data package sedxr._datasets: mapped in package-dir, every
    sub-folder listed in packages, every file matched by package-data.  Because the list of
    packages is explicit, every sedxr sub-package must be in it too."""
    import fnmatch

    with open(REPO / "pyproject.toml", "rb") as f:
        cfg = tomllib.load(f)["tool"]["setuptools"]
    assert cfg.get("package-dir", {}).get("sedxr._datasets") == "datasets", (
        "package-dir must map sedxr._datasets"
    )
    packages = cfg.get("packages")
    assert isinstance(packages, list), "packages must be an explicit list (discovery cannot see datasets/)"
    root = REPO / "datasets"
    data_packages = {"sedxr._datasets": root} | {
        f"sedxr._datasets.{p.name}": p for p in root.iterdir() if p.is_dir() and p.name != "__pycache__"
    }
    code_packages = {
        ".".join(p.relative_to(REPO).parts)
        for p in (REPO / "sedxr").rglob("*")
        if p.is_dir() and p.name != "__pycache__" and any(p.glob("*.py"))
    } | {"sedxr"}
    missing = sorted((set(data_packages) | code_packages) - set(packages))
    assert not missing, f"packages in pyproject.toml misses {missing}"
    package_data = cfg.get("package-data", {})
    for name, folder in data_packages.items():
        for file in folder.iterdir():
            if file.is_file():
                assert any(fnmatch.fnmatch(file.name, pat) for pat in package_data.get(name, [])), (
                    f"{file.relative_to(REPO)} is not matched by package-data {name!r}"
                )
