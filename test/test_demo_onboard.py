"""squeal-demo on the onboard sample bag: microphone, speed and IMU only, curve radius estimated live.

The bag has no /track/curve_radius and no /friction_modifier/state: the demo replays the inputs it
has, starts the curvature estimator for /imu and uses the onboard parameters. The one squealing
passage of the 120 m curve must be found, matched and requested, live and offline.
"""
from __future__ import annotations

import os
from pathlib import Path

import yaml

from squeal_ros.cli import demo
from squeal_ros.model import presets

BAGS = Path(__file__).resolve().parents[1] / 'bags'
DOMAIN = int(os.environ.get('SQUEAL_TEST_DOMAIN_BASE', 170)) + 8


def test_onboard_bag_inputs_and_parameters():
    played, truth, mounting = demo.inspect_bag(BAGS / 'onboard_run')
    assert played == ['/mic/audio', '/train/speed', '/imu'] and mounting == 'onboard'
    assert [e['kind'] for e in truth['events']] == ['squeal_train']
    params = yaml.safe_load((presets.config_dir() / 'nodes' / 'demo_onboard.yaml').read_text())
    assert params['detector']['ros__parameters'] == {'mounting': 'onboard', 'sample_rate_hz': 24000.0}
    assert params['predictor']['ros__parameters']['mounting'] == 'onboard'
    assert 'curvature_estimator' in params


def test_onboard_demo_live(tmp_path, capsys):
    code = demo.main(['--bag', str(BAGS / 'onboard_run'), '-o', str(tmp_path / 'demo'), '--domain-id', str(DOMAIN)])
    out = capsys.readouterr().out
    assert code == 0, out
    rows, n_requests = demo.live_summary(tmp_path / 'demo' / 'live_bag', demo.inspect_bag(BAGS / 'onboard_run')[1], 2.0)
    (row,) = rows
    assert row['found'] and row['matched'] and row['request'] and row['predicted_fundamentals'] > 0, row
    assert n_requests == 1
