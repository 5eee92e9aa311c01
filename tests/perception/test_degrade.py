"""Each degradation changes what it claims to, repeatably, and bad specs are rejected."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from iarc_gym.perception import Camera, CircleDetector, DegradeParams, Degrader, SceneRenderer
from iarc_gym.perception.degrade import DEGRADATIONS, check_degradations, motion_kernel
from iarc_gym.rules import get_rules

RULES = get_rules("firmware")


@pytest.fixture(scope="module")
def scene():
    cam = Camera()
    pose = cam.pose([0.3, 0.2, 1.5], [0.0, 0.0, 0.4])
    tpos = np.array([[0.3, 0.2], [0.9, 0.5], [-0.2, -0.3]])
    tdir = np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0]])
    img = SceneRenderer(RULES, cam).render(
        pose,
        tpos,
        tdir,
        np.ones(3, bool),
        obstacle_pos=np.array([[5.0, 5.0]]),
        pole_height=np.array([1.0]),
    )
    return cam, pose, tpos, img


def grad_energy(img):
    g = cv2.cvtColor(img, cv2.COLOR_RGB2GRAY).astype(float)
    return np.mean(np.diff(g, axis=1) ** 2), np.mean(np.diff(g, axis=0) ** 2)


def psnr(a, b):
    mse = np.mean((a.astype(float) - b.astype(float)) ** 2)
    return 10 * np.log10(255.0**2 / max(mse, 1e-12))


def test_severity_zero_is_the_identity(scene):
    img = scene[3]
    out = Degrader({name: 0 for name in DEGRADATIONS}).apply(img, np.random.default_rng(0))
    assert np.array_equal(out, img) and out is not img


def test_motion_blur_smears_along_the_image_motion(scene):
    img = scene[3]
    gx0, gy0 = grad_energy(img)
    d = Degrader({"motion_blur": 4})
    along_x = d.apply(img, image_velocity_px_s=(400.0, 0.0))
    along_y = d.apply(img, image_velocity_px_s=(0.0, 400.0))
    gx, gy = grad_energy(along_x)
    assert gx / gx0 < 0.6 * (gy / gy0)  # x gradients lose far more than y ones
    gx, gy = grad_energy(along_y)
    assert gy / gy0 < 0.6 * (gx / gx0)
    # faster motion, longer smear
    fast = d.apply(img, image_velocity_px_s=(1500.0, 0.0))
    assert grad_energy(fast)[0] < grad_energy(along_x)[0]
    k = motion_kernel(9.0, 0.0)
    assert k.sum() == pytest.approx(1.0) and np.count_nonzero(k.sum(axis=1)) == 1


def test_defocus_removes_detail_more_with_severity(scene):
    img = scene[3]
    sharp = [
        cv2.Laplacian(
            cv2.cvtColor(Degrader({"defocus": s}).apply(img), cv2.COLOR_RGB2GRAY), cv2.CV_64F
        ).var()
        for s in range(6)
    ]
    assert all(a > b for a, b in zip(sharp, sharp[1:], strict=False))


def test_noise_has_the_stated_sigma_and_follows_the_seed(scene):
    img = np.full((200, 200, 3), 128, np.uint8)
    p = DegradeParams()
    d = Degrader({"noise": 3}, p)
    a = d.apply(img, np.random.default_rng(5))
    b = d.apply(img, np.random.default_rng(5))
    c = d.apply(img, np.random.default_rng(6))
    assert np.array_equal(a, b) and not np.array_equal(a, c)
    assert np.std(a.astype(float) - 128) == pytest.approx(p.noise_sigma[3], rel=0.1)
    with pytest.raises(ValueError, match="Generator"):
        d.apply(img)


def test_exposure_brightens_or_darkens(scene):
    img = scene[3]
    up = [Degrader({"exposure": s}).apply(img).mean() for s in range(6)]
    assert all(a < b for a, b in zip(up, up[1:], strict=False))
    clipped = (Degrader({"exposure": 5}).apply(img) == 255).mean()
    assert clipped > (img == 255).mean()
    dark = Degrader({"exposure": 3}, DegradeParams(exposure_sign=-1)).apply(img)
    assert dark.mean() < img.mean()


def test_compression_loses_more_with_severity(scene):
    img = scene[3]
    q = [psnr(img, Degrader({"compression": s}).apply(img)) for s in range(1, 6)]
    assert all(a > b for a, b in zip(q, q[1:], strict=False))
    assert q[-1] < 35


def test_detection_survives_every_degradation_without_crashing(scene):
    cam, pose, tpos, img = scene
    det = CircleDetector(RULES, cam)
    for name in DEGRADATIONS:
        for sev in (1, 3, 5):
            out = Degrader({name: sev}).apply(img, np.random.default_rng(0), (200.0, 50.0))
            assert out.shape == img.shape and out.dtype == np.uint8
            d = det.detect(out, pose)
            if sev == 1:
                assert len(d) >= 2, (name, sev)


def test_bad_specs_are_rejected():
    with pytest.raises(ValueError, match="unknown degradation"):
        check_degradations({"fog": 1})
    with pytest.raises(ValueError, match="severity"):
        check_degradations({"noise": 6})
    with pytest.raises(TypeError, match="int"):
        check_degradations({"noise": 1.5})
    with pytest.raises(TypeError, match="mapping"):
        check_degradations(["noise"])
    with pytest.raises(ValueError, match="levels"):
        DegradeParams(noise_sigma=(0.0, 1.0))
    assert check_degradations({"noise": 0, "defocus": 2}) == {"defocus": 2}
