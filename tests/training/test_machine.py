"""The machine fields of a training card (iarc_gym/training/machine.py)."""

from __future__ import annotations

import os
import platform
import zipfile

import numpy as np
import pytest

from iarc_gym.agents.learned import file_sha256
from iarc_gym.training.machine import (
    LIBRARIES,
    cpu_name,
    library_version,
    machine_fields,
    parameters_sha256,
)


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


def test_the_parameters_digest_ignores_the_file_and_follows_the_weights(tmp_path):
    pytest.importorskip("torch")
    pytest.importorskip("stable_baselines3")
    import gymnasium as gym
    import torch
    from stable_baselines3 import PPO

    model = PPO("MlpPolicy", gym.make("CartPole-v1"), seed=0, device="cpu")
    model.save(tmp_path / "a.zip")
    # the same entries in another file (a comment, written again): another file hash
    with (
        zipfile.ZipFile(tmp_path / "a.zip") as src,
        zipfile.ZipFile(tmp_path / "b.zip", "w") as dst,
    ):
        for item in src.infolist():
            dst.writestr(item.filename, src.read(item))
        dst.comment = b"written again"
    assert file_sha256(tmp_path / "a.zip") != file_sha256(tmp_path / "b.zip")
    assert parameters_sha256(tmp_path / "a.zip") == parameters_sha256(tmp_path / "b.zip")
    with torch.no_grad():
        next(model.policy.parameters()).view(-1)[0] += 1e-6
    model.save(tmp_path / "c.zip")
    assert parameters_sha256(tmp_path / "c.zip") != parameters_sha256(tmp_path / "a.zip")
