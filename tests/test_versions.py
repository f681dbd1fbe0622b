"""Installed versions found without importlib.metadata, against importlib.metadata itself."""

from __future__ import annotations

from importlib.metadata import version

import pytest

from modelgen.process.versions import installed_version


@pytest.mark.parametrize("package", ["casadi", "numpy", "sympy", "threadpoolctl"])
def test_version_from_the_dist_info_directory_is_the_metadata_version(package):
    assert installed_version.__wrapped__(package) == version(package)


def test_the_version_is_the_imported_module_s_own():
    import casadi
    import numpy

    assert installed_version.__wrapped__("numpy") == numpy.__version__
    assert installed_version.__wrapped__("casadi") == casadi.__version__


def test_a_package_that_is_not_installed_has_no_version():
    assert installed_version.__wrapped__("no-such-package-here") is None
