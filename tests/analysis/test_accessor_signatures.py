"""The ``.sed`` accessor methods show their free functions' signatures and docstrings."""

import inspect

import xarray as xr

import sedxr.analysis as A
from sedxr.accessor import SedDataArrayAccessor, SedDatasetAccessor


def _methods(cls):
    return {n: m for n, m in vars(cls).items() if not n.startswith("_") and callable(m)} | (
        {n: m for n, m in vars(cls.__mro__[1]).items() if not n.startswith("_") and callable(m)})


def test_every_method_has_its_function_signature_and_doc():
    methods = _methods(SedDatasetAccessor) | _methods(SedDataArrayAccessor)
    assert len(methods) == 36
    for name, method in methods.items():
        func = getattr(A, name)
        params = list(inspect.signature(func).parameters.values())[1:]
        assert list(inspect.signature(method).parameters.values())[1:] == params, name
        assert inspect.getdoc(func) in method.__doc__, name
    bound = xr.Dataset().sed.mu_b
    assert str(inspect.signature(bound)) == "(*, z_r=None, stress: 'str' = 'auto') -> 'xr.DataArray'"
    assert "**kwargs" not in str(inspect.signature(xr.Dataset().sed.Z))
