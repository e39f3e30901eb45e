"""``curvature_estimator``: curve radius from an IMU yaw rate and the speed (onboard use).

Topics (relative names: resolved in the node's namespace; remappable; QoS overridable with
``qos_overrides.<topic>.<publisher|subscription>.<policy>``):

- subscribes ``imu`` sensor_msgs/Imu (``angular_velocity.z`` in rad/s, z up
  as REP-103 base_link) and ``train/speed`` std_msgs/Float64 (m/s), both best
  effort, volatile (they match default-QoS and sensor-QoS publishers);
- publishes ``track/curve_radius`` std_msgs/Float64 (reliable, volatile,
  depth 10; m, +inf on tangent track) at ``publish_rate_hz`` while both
  inputs are fresh; nothing while either is stale, so that the predictor
  sees the radius go stale instead of a frozen value;
- ``/diagnostics`` at 1 Hz.

R = V / yaw rate with the filter and thresholds of
:mod:`squeal_ros.runtime.curvature` (low-pass on curvature, hold below a minimum
speed, tangent above a maximum radius with hysteresis). The filter runs on
the arrival time of the IMU messages (node clock).
"""
from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

from sensor_msgs.msg import Imu
from std_msgs.msg import Float64

from squeal_ros.nodes.base import SquealNode, callback_or_log
from squeal_ros.nodes.diagnostics import ERROR, OK, STALE, WARN, Health
from squeal_ros.nodes.params import Param
from squeal_ros.nodes.qos import EVENTS, SENSOR, Endpoint
from squeal_ros.nodes.runner import spin_node
from squeal_ros.runtime.curvature import CurvatureConfig, CurvatureEstimator
from squeal_ros.runtime.monitor import InputMonitor
from squeal_ros.validation import ParameterError, check_speed
from squeal_ros.wire import IMU_TOPIC, RADIUS_TOPIC, SPEED_TOPIC

__all__ = ['CurvatureEstimatorNode', 'PARAMS', 'main']

_C = CurvatureConfig
PARAMS = (
    Param.from_field(_C, 'time_constant_s'),
    Param.from_field(_C, 'min_speed_m_s'),
    Param.from_field(_C, 'max_radius_m'),
    Param.from_field(_C, 'hysteresis'),
    Param.from_field(_C, 'max_yaw_rate_rad_s'),
    Param('publish_rate_hz', 10.0, 'rate of track/curve_radius', 'Hz', 0.1, 1000.0),
    Param('input_timeout_s', 1.0, 'IMU or speed older than this is stale (no radius published)', 's',
          0.0, 3600.0, lo_open=True),
)

ENDPOINTS = (
    Endpoint('subscription', IMU_TOPIC, 'sensor_msgs/msg/Imu', SENSOR, 'yaw rate angular_velocity.z, rad/s, z up'),
    Endpoint('subscription', SPEED_TOPIC, 'std_msgs/msg/Float64', SENSOR, 'train speed, m/s'),
    Endpoint('publisher', RADIUS_TOPIC, 'std_msgs/msg/Float64', EVENTS,
             'curve radius estimate, m (+inf: tangent), at publish_rate_hz while the inputs are fresh'),
)


class CurvatureEstimatorNode(SquealNode):
    """The onboard curve-radius estimator."""

    COMMAND = 'squeal-curvature'
    SUMMARY = 'curve radius from an IMU yaw rate and the speed (onboard use)'
    NODE_NAME = 'curvature_estimator'
    PARAMS = PARAMS
    ENDPOINTS = ENDPOINTS

    def __init__(self, **kwargs: Any) -> None:
        super().__init__('curvature_estimator', **kwargs)
        self.last_error = ''
        self.estimator = CurvatureEstimator(self._config(self.params))
        self.imu_in = InputMonitor('imu', self.params['input_timeout_s'])
        self.speed_in = InputMonitor('speed', self.params['input_timeout_s'])
        self.make_subscription(Imu, IMU_TOPIC, callback_or_log(self, self._on_imu))
        self.make_subscription(Float64, SPEED_TOPIC, callback_or_log(self, self._on_speed))
        self._pub = self.make_publisher(Float64, RADIUS_TOPIC)
        self._timer = self.create_timer(1.0 / self.params['publish_rate_hz'], self._publish)
        self.published = 0
        self.start_diagnostics()

    @staticmethod
    def _config(values: Mapping[str, Any]) -> CurvatureConfig:
        return CurvatureConfig(values['time_constant_s'], values['min_speed_m_s'], values['max_radius_m'],
                               values['hysteresis'], values['max_yaw_rate_rad_s'])

    def check_params(self, values: Mapping[str, Any]) -> None:
        self._config(values)

    def apply_params(self, values: Mapping[str, Any], old: Mapping[str, Any]) -> None:
        self.estimator.config = self._config(values)
        for monitor in (self.imu_in, self.speed_in):
            monitor.timeout_s = values['input_timeout_s']
        if values['publish_rate_hz'] != old['publish_rate_hz']:
            self._timer = self.replace_timer(self._timer, values['publish_rate_hz'], self._publish)

    def _on_speed(self, msg: Float64) -> None:
        self.take(self.speed_in, check_speed, msg.data)

    def _on_imu(self, msg: Imu) -> None:
        now = self.now_s()
        if not self.speed_in.fresh(now):
            self.imu_in.reject(now, 'no fresh speed to divide the yaw rate by')
            return
        try:
            self.estimator.update(now, msg.angular_velocity.z, self.speed_in.value)
        except ParameterError as exc:
            self.imu_in.reject(now, str(exc))
            return
        self.imu_in.accept(now, msg.angular_velocity.z)

    def _publish(self) -> None:
        now = self.now_s()
        radius = self.estimator.radius_m
        if radius is None or not (self.imu_in.fresh(now) and self.speed_in.fresh(now)):
            return
        self._pub.publish(Float64(data=radius))
        self.published += 1

    def health(self) -> Health:
        now = self.now_s()
        h = Health(OK, 'estimating')
        for monitor in (self.imu_in, self.speed_in):
            h.values.update(monitor.summary(now))
            if not monitor.fresh(now):
                h.raise_to(STALE, f'{monitor.name} stale (age {monitor.age_s(now):.1f} s > '
                                  f'{monitor.timeout_s:g} s): radius not published')
            err = monitor.recent_error(now, 5.0)
            if err:
                h.raise_to(WARN, f'{monitor.name} rejected: {err}')
        if self.last_error:
            h.raise_to(ERROR, self.last_error)
        radius = self.estimator.radius_m
        kappa = self.estimator.curvature_per_m
        h.values['radius [m]'] = 'none' if radius is None else ('inf' if math.isinf(radius) else f'{radius:.1f}')
        h.values['curvature [1/m]'] = 'none' if kappa is None else f'{kappa:.6f}'
        h.values['published'] = str(self.published)
        return h


def main(args: Sequence[str] | None = None) -> int:
    """``squeal-curvature [--ros-args ...]``."""
    return spin_node(CurvatureEstimatorNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
