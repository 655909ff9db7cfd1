"""Camera degradations that make rendered frames look recorded: blur, exposure, noise, JPEG.

Clean renders are far easier for SfM than real frames, so each frame gets motion blur from the
robot's speed and turn rate, a slowly drifting exposure and white balance (partly corrected by
auto-exposure), vignetting, signal-dependent sensor noise, optional radial distortion and JPEG.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from visrssi.twin.processes import ornstein_uhlenbeck
from visrssi.twin.render import Camera
from visrssi.twin.settings import DegradeSettings


@dataclass(frozen=True)
class FrameMotion:
    """What the camera did during the exposure, plus the session's exposure state at that time."""

    speed_m_s: float
    yaw_rate_rad_s: float
    exposure_ev: float
    white_balance: tuple[float, float, float]


def session_exposure(rng: np.random.Generator, times_s: np.ndarray, degrade: DegradeSettings):
    """Exposure drift (EV) and white-balance gains (RGB) for each frame time of a session."""
    ev = ornstein_uhlenbeck(rng, times_s, degrade.exposure_drift_ev, degrade.exposure_tau_s)[:, 0]
    wb = 1.0 + ornstein_uhlenbeck(rng, times_s, degrade.white_balance_drift,
                                  degrade.exposure_tau_s, dims=3)
    return ev, wb


def _blur_kernel(length_x: float, length_y: float) -> np.ndarray | None:
    length = math.hypot(length_x, length_y)
    if length < 1.0:
        return None
    size = int(math.ceil(length)) | 1
    kernel = np.zeros((size, size), np.float32)
    c = size // 2
    dx, dy = 0.5 * length_x, 0.5 * length_y
    cv2.line(kernel, (int(round(c - dx)), int(round(c - dy))), (int(round(c + dx)), int(round(c + dy))),
             1.0, 1, cv2.LINE_AA)
    return kernel / kernel.sum()


class Degrader:
    def __init__(self, camera: Camera, degrade: DegradeSettings):
        self.camera, self.p = camera, degrade
        yy, xx = np.mgrid[0:camera.height, 0:camera.width].astype(np.float32)
        r2 = ((xx - camera.cx) ** 2 + (yy - camera.cy) ** 2) / (camera.cx**2 + camera.cy**2)
        self.vignette = (1.0 - self.p.vignetting * r2)[..., None].astype(np.float32)
        self.distortion_maps = None
        k1 = self.p.radial_k1
        if k1:
            # COLMAP's RADIAL model distorts x_d = x_u (1 + k1 |x_u|^2); remap needs, for each
            # distorted output pixel, its undistorted source, found by fixed-point iteration.
            xd, yd = (xx - camera.cx) / camera.fx, (yy - camera.cy) / camera.fy
            xu, yu = xd.copy(), yd.copy()
            for _ in range(8):
                scale = 1.0 + k1 * (xu**2 + yu**2)
                xu, yu = xd / scale, yd / scale
            self.distortion_maps = (xu * camera.fx + camera.cx, yu * camera.fy + camera.cy)

    def apply(self, img: np.ndarray, motion: FrameMotion, rng: np.random.Generator) -> np.ndarray:
        """float RGB [H, W, 3] in [0, 1] -> degraded uint8 RGB."""
        p, cam = self.p, self.camera
        if not p.enabled:
            return (img * 255.0 + 0.5).astype(np.uint8)
        t_exp = p.exposure_time_s
        # Turning sweeps the image sideways; driving and vibration smear it a little too.
        blur_x = abs(motion.yaw_rate_rad_s) * t_exp * cam.fx + motion.speed_m_s * t_exp * cam.fx * 0.1
        blur_y = rng.uniform(0.0, p.vibration_px)
        kernel = _blur_kernel(blur_x, blur_y)
        if kernel is not None:
            img = cv2.filter2D(img, -1, kernel, borderType=cv2.BORDER_REFLECT)
        if p.defocus_px > 0:
            img = cv2.GaussianBlur(img, (0, 0), p.defocus_px)
        img = img * self.vignette
        gain = 2.0 ** motion.exposure_ev
        gain *= (0.45 / max(float(img.mean()), 1e-3)) ** p.auto_exposure
        img *= (gain * np.asarray(motion.white_balance)).astype(np.float32)
        # Photon noise grows with the signal, read noise does not.
        sigma = np.maximum(img, 0.0)
        sigma *= np.float32(p.shot_noise ** 2)
        sigma += np.float32(p.read_noise ** 2)
        np.sqrt(sigma, out=sigma)
        sigma *= rng.standard_normal(img.shape, dtype=np.float32)
        img += sigma
        if self.distortion_maps is not None:
            img = cv2.remap(img, *self.distortion_maps, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT)
        return (np.clip(img, 0.0, 1.0) * 255.0 + 0.5).astype(np.uint8)

    def encode(self, rgb: np.ndarray) -> bytes:
        ok, buf = cv2.imencode(".jpg", np.ascontiguousarray(rgb[..., ::-1]),
                               [cv2.IMWRITE_JPEG_QUALITY, int(self.p.jpeg_quality)])
        if not ok:
            raise RuntimeError("OpenCV failed to encode a JPEG frame")
        return buf.tobytes()
