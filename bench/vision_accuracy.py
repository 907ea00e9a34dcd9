#!/usr/bin/env python3
"""Accuracy tables of β_p on rendered ground truth (docs/vision.md), run by hand.

Per-level table of the paper's static test (Figs. 11-12) for the calibrated least-squares
estimator, the same eye tracks fed to Eq. 20-21 as printed, and robustness rows (backgrounds,
gains, noise, JPEG, distances, Haar fallback, pivot mismatch).
Usage: .venv/bin/python bench/vision_accuracy.py
"""
from __future__ import annotations

import cv2
import numpy as np

from headchair_vision.core.homography import beta_paper
from headchair_vision.core.pipeline import FrameProcessor
from headchair_vision.core.render import RenderConfig, eyes_in_frame
from headchair_vision.core.sequences import render_sequence, sequence


def run(name: str, **cfg):
    config = RenderConfig(**cfg)
    proc = FrameProcessor()
    out = []
    for fp, img in render_sequence(config, sequence(name)):
        res = proc.process(img, fp.t, config.camera_matrix)
        out.append((fp, res))
    return config, out


def summary(config, results):
    calibrated, errs, visible, valid, false = False, [], 0, 0, 0
    for fp, res in results:
        calibrated = calibrated or res.calibrated
        if not eyes_in_frame(config, fp.pose):
            false += res.valid
            continue
        if not calibrated:
            continue
        visible += 1
        if res.valid:
            valid += 1
            errs.append(abs(np.degrees(res.beta_p) - fp.pose.yaw_deg))
    e = np.array(errs)
    return e.mean(), e.max(), 100.0 * valid / max(visible, 1), false


def main() -> None:
    cv2.setNumThreads(1)
    config, results = run('static')
    k = config.camera_matrix
    eyes_mm = (-31.5, -config.face_offset_mm[1], 31.5, -config.face_offset_mm[1])
    print('| level | β_p mean (LS) | MAE (LS) | max (LS) | β_p mean (Eq. 21) | MAE (Eq. 21) '
          '| frames |')
    print('|---:|---:|---:|---:|---:|---:|---:|')
    levels = {}
    for fp, res in results:
        if fp.settled and res.valid:
            paper = np.degrees(beta_paper(res.right_eye, res.left_eye, k, eyes_mm)[0])
            levels.setdefault(round(fp.pose.yaw_deg), []).append((np.degrees(res.beta_p), paper))
    for lv in sorted(levels):
        v = np.array(levels[lv])
        print(f'| {lv:+d}° | {v[:, 0].mean():+.2f}° | {np.abs(v[:, 0] - lv).mean():.2f}° | '
              f'{np.abs(v[:, 0] - lv).max():.2f}° | {np.nanmean(v[:, 1]):+.1f}° | '
              f'{np.nanmean(np.abs(v[:, 1] - lv)):.1f}° | {len(v)} |')
    mae, mx, avail, false = summary(config, results)
    print(f'\nall frames after calibration (holds and ramps): MAE {mae:.2f}°, max {mx:.2f}°, '
          f'estimate on {avail:.1f} % of face-visible frames\n')
    print('| condition | sequence | MAE | max | estimate on | estimates without face |')
    print('|---|---|---:|---:|---:|---:|')
    rows = [('cluttered, 320x240 (default)', 'static', {}),
            ('plain wall', 'static_quick', dict(background='plain')),
            ('noise σ 8', 'static_quick', dict(noise_sigma=8.0)),
            ('noise σ 6 + JPEG q60 + gamma 1.3', 'static_quick',
             dict(noise_sigma=6.0, jpeg_quality=60, gamma=1.3, background='noisy')),
            ('gains 0.6-1.4 + noise σ 5', 'lighting', dict(noise_sigma=5.0)),
            ('skin-coloured wall (Haar fallback)', 'static_quick', dict(background='skin')),
            ('face at 400 mm', 'static_quick', dict(face_distance_mm=400.0)),
            ('face at 1000 mm', 'static_quick', dict(face_distance_mm=1000.0)),
            ('off-centre face (60, 30) mm', 'static_quick', dict(face_offset_mm=(60.0, 30.0))),
            ('small face: f 200 px (21 px between the eyes)', 'static', dict(focal_px=200.0)),
            ('small face: f 150 px (16 px between the eyes)', 'static', dict(focal_px=150.0)),
            ('640x480, f 500, 450 mm', 'static_quick',
             dict(width=640, height=480, focal_px=500.0, face_distance_mm=450.0)),
            ('driving demo script', 'driving', {}),
            ('face leaves the frame', 'face_loss', {}),
            ('true pivot 80 mm (assumed 100)', 'static_quick', dict(pivot_behind_mm=80.0)),
            ('true pivot 130 mm (assumed 100)', 'static_quick', dict(pivot_behind_mm=130.0))]
    for label, name, cfg in rows:
        c, r = (config, results) if name == 'static' and not cfg else run(name, **cfg)
        mae, mx, avail, false = summary(c, r)
        print(f'| {label} | {name} | {mae:.2f}° | {mx:.2f}° | {avail:.1f} % | {false} |')


if __name__ == '__main__':
    main()
