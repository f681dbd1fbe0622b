"""Canonical model fixtures shared by many tests (built once per session)."""

from __future__ import annotations

import os

import pytest

from modelgen.numeric.codegen import find_compiler
from modelgen.pipeline import Model, load_model


def pytest_configure(config):
    config.addinivalue_line("markers", "heavy: numerics that take the compiled kernel seconds and the CasADi "
                                       "virtual machine hours; skipped on a machine without a C compiler")


def pytest_collection_modifyitems(config, items):
    """Without a C compiler modelgen falls back to the CasADi virtual machine, which these tests would take
    hours on; the fallback itself is tested (test_faults, test_integrate, test_kernel, test_codegen)."""
    if find_compiler() is not None or os.environ.get("MODELGEN_TEST_HEAVY") == "1":
        return
    skip = pytest.mark.skip(reason="no C compiler: too slow on the CasADi virtual machine")
    for item in items:
        if "heavy" in item.keywords:
            item.add_marker(skip)


@pytest.fixture(scope="session", autouse=True)
def _isolated_cache(tmp_path_factory):
    """Compiled libraries go to a per-session cache, never the user's."""
    os.environ["MODELGEN_CACHE_DIR"] = str(tmp_path_factory.mktemp("modelgen-cache"))


@pytest.fixture(scope="session")
def seed_case_1() -> Model:
    return load_model("double-mesh-helical", {"case": "I"})


@pytest.fixture(scope="session")
def seed_case_2() -> Model:
    return load_model("double-mesh-helical", {"case": "II"})


@pytest.fixture(scope="session")
def helical_pair() -> Model:
    return load_model("helical-pair")


@pytest.fixture(scope="session")
def spur_pair() -> Model:
    return load_model("spur-pair")


@pytest.fixture(scope="session")
def duffing() -> Model:
    return load_model("duffing")


@pytest.fixture(scope="session")
def clearance() -> Model:
    return load_model("clearance-oscillator")
