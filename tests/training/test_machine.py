"""The machine fields of a training card (iarc_gym/training/machine.py)."""

from __future__ import annotations

import os
import platform

import numpy as np

from iarc_gym.training import native
from iarc_gym.training.machine import LIBRARIES, cpu_name, library_version, machine_fields


def test_the_fields_name_the_cpu_cores_threads_and_library_versions():
    f = machine_fields(3)
    assert f["cpu"] == cpu_name() and f["cpu"]
    assert f["cpu_count"] == os.cpu_count() and f["torch_threads"] == 3
    assert f["python"] == platform.python_version() and f["numpy"] == np.__version__
    assert set(f) == {"cpu", "cpu_count", "torch_threads", "python", *LIBRARIES} - {"sb3_contrib"}
    assert "sb3_contrib" in machine_fields(1, sb3_contrib=True)


def test_a_library_that_is_not_installed_has_no_version():
    assert library_version("numpy") == np.__version__
    assert library_version("no_such_module_of_iarc_gym") is None


def test_the_native_backend_names_the_same_cpu():
    assert native._cpu_name() == cpu_name()
