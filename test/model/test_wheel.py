"""Tests of squeal_ros.model.wheel: modal mobilities, presets, annular plate."""
import math

import numpy as np
import pytest

from squeal_ros.model import presets
from squeal_ros.model.wheel import ModalWheel, WheelMode, annular_plate_frequency, load_wheel, wheel_from_dict
from squeal_ros.validation import ParameterError

ALL_WHEELS = presets.available('wheels')


def test_presets_exist():
    for name in ('metro_monobloc', 'two_disk_rig', 'review_single_mode', 'review_two_mode'):
        assert name in ALL_WHEELS


def test_annular_plate_frequencies_two_disk_rig_table2():
    # doc/model.md check 6: two-disk rig paper eq. 1 and Table 2.
    lam2 = [4.87, 4.0, 6.2, 12.6, 29.876]
    f = annular_plate_frequency(lam2, 0.2125, 0.015, 117.75, 200e9, 0.3)
    np.testing.assert_allclose(f, [394, 323, 500, 1017, 2412], rtol=3e-3)


def test_metro_wheel_axial_modes_up_to_6khz():
    w = load_wheel('metro_monobloc')
    assert w.diameter_m == pytest.approx(0.86)
    axial0 = {m.nodal_diameters: m.frequency_hz for m in w.modes if m.family == 'axial' and m.nodal_circles == 0}
    # control-measures paper, section 4: 265 (0,1), 353 (0,0), 468 (0,2), 1167 (0,3), 2008 (0,4) Hz
    assert axial0[0] == 353.0 and axial0[1] == 265.0 and axial0[2] == 468.0
    assert axial0[3] == 1167.0 and axial0[4] == 2008.0
    assert max(axial0.values()) > 5500.0
    assert sorted(axial0) == list(range(9))


def test_single_mode_point_mobility_closed_form():
    # Y = i w phi^2 / (w0^2 - w^2 + 2 i zeta w0 w); at resonance 1 / (2 zeta m w0).
    w = load_wheel('review_single_mode').with_damping_ratio(1e-3)
    w0 = 2 * math.pi * 1003.0
    y = w.mobility_vl(np.array([w0]))[0]
    assert y[1, 1] == pytest.approx(1.0 / (2e-3 * 156.0 * w0), rel=1e-12)
    assert y[0, 0] == 0 and y[0, 1] == 0
    wl = np.array([0.3 * w0])  # stiffness-controlled below resonance: Y ~ i w / k
    assert w.mobility_vl(wl)[0, 1, 1].imag == pytest.approx(wl[0] / (156.0 * (w0**2 - wl[0] ** 2)), rel=1e-5)


@pytest.mark.parametrize('name', ALL_WHEELS)
@pytest.mark.parametrize('offset', [-0.02, 0.0, 0.015])
def test_passivity_and_reciprocity(name, offset):
    # doc/model.md check 3: Re Y_ii >= 0 at every frequency; Y symmetric.
    w = load_wheel(name)
    omega = 2 * math.pi * np.geomspace(1.0, 20000.0, 20000)
    y = w.mobility_vl(omega, offset)
    assert np.all(y[:, 0, 0].real >= 0.0) and np.all(y[:, 1, 1].real >= 0.0)
    np.testing.assert_allclose(y[:, 0, 1], y[:, 1, 0], rtol=1e-12, atol=0)
    # The 2x2 real part is positive semi-definite (power absorbed for any force).
    det = y[:, 0, 0].real * y[:, 1, 1].real - y[:, 0, 1].real ** 2
    assert np.all(det >= -1e-12 * np.abs(y[:, 0, 0].real * y[:, 1, 1].real).max())


def test_lateral_offset_moves_normal_amplitude():
    # De Beer 2003 eqs 8-9: Y_vl(x) = Y_vl0 + x Y_l,m0 ; Y_vv(x) = Y_vv0 + 2 x Y_v,m0 + x^2 Y_mm0.
    w = load_wheel('metro_monobloc')
    omega = 2 * math.pi * np.array([700.0, 2500.0])
    x = 0.012
    y0, yx = w.mobility_vl(omega, 0.0), w.mobility_vl(omega, x)
    d = w.modal_factor(omega)
    pv = np.array([m.phi_vertical for m in w.modes])
    pl = np.array([m.phi_lateral for m in w.modes])
    pr = np.array([m.phi_rotation for m in w.modes])
    y_vm, y_lm, y_mm = (d * pv * pr).sum(-1), (d * pl * pr).sum(-1), (d * pr * pr).sum(-1)
    np.testing.assert_allclose(yx[:, 0, 1], y0[:, 0, 1] + x * y_lm, rtol=1e-12)
    np.testing.assert_allclose(yx[:, 0, 0], y0[:, 0, 0] + 2 * x * y_vm + x**2 * y_mm, rtol=1e-12)
    np.testing.assert_allclose(yx[:, 1, 1], y0[:, 1, 1], rtol=1e-12)


def test_modal_mass_normalisation():
    w = load_wheel('review_two_mode')
    assert w.modes[0].phi_vertical == pytest.approx(5.5e-2 / math.sqrt(0.5))
    assert w.modes[1].phi_lateral == pytest.approx(0.35 / math.sqrt(0.5))


def test_added_damping_lowers_peak():
    w = load_wheel('metro_monobloc')
    wd = w.with_added_damping(0.002)  # loss factor eta -> zeta += eta / 2
    assert wd.modes[4].damping_ratio == pytest.approx(1e-4 + 1e-3)
    w0 = wd.modes[4].omega
    assert abs(wd.mobility_vl(np.array([w0]))[0, 1, 1]) < abs(w.mobility_vl(np.array([w0]))[0, 1, 1]) / 5


def _base():
    return {'name': 'w', 'diameter_m': 0.9, 'modes': [
        {'family': 'axial', 'n': 3, 'm': 0, 'frequency_hz': 1000.0, 'damping_ratio': 1e-4, 'phi_lateral': 0.1}]}


@pytest.mark.parametrize('path,value,expect', [
    (('modes', 0, 'frequency_hz'), 0.0, 'wheel.modes[0].frequency_hz'),
    (('modes', 0, 'frequency_hz'), -5.0, 'wheel.modes[0].frequency_hz'),
    (('modes', 0, 'damping_ratio'), 1.0, 'wheel.modes[0].damping_ratio'),
    (('modes', 0, 'damping_ratio'), 0.0, 'wheel.modes[0].damping_ratio'),
    (('modes', 0, 'phi_lateral'), float('nan'), 'wheel.modes[0].phi_lateral'),
    (('modes', 0, 'modal_mass_kg'), -1.0, 'wheel.modes[0].modal_mass_kg'),
    (('modes', 0, 'family'), 'torsional', 'wheel.modes[0].family'),
    (('modes', 0, 'frequncy_hz'), 1000.0, 'wheel.modes[0].frequncy_hz'),
    (('diameter_m',), 'big', 'wheel.diameter_m'),
])
def test_bad_fields_named(path, value, expect):
    data = _base()
    target = data
    for key in path[:-1]:
        target = target[key]
    target[path[-1]] = value
    with pytest.raises(ParameterError) as err:
        wheel_from_dict(data)
    assert err.value.field == expect
    assert expect in str(err.value) and 'allowed' in str(err.value)


def test_unknown_preset_lists_choices():
    with pytest.raises(ParameterError) as err:
        wheel_from_dict({'preset': 'no_such_wheel'})
    assert 'metro_monobloc' in str(err.value)


def test_empty_modes_refused():
    with pytest.raises(ParameterError):
        ModalWheel('w', (), 0.9)
    with pytest.raises(ParameterError):
        wheel_from_dict({'name': 'w', 'diameter_m': 0.9, 'modes': []})


def test_mode_labels():
    assert WheelMode('axial', 4, 0, 1.0, 1e-4, 0, 1).label == '(4,0)'
    assert WheelMode('radial', 2, None, 1.0, 1e-4, 1, 0).label == '(2,R)'


def test_frequency_uncertainty_per_mode():
    from squeal_ros.model.wheel import DEFAULT_FREQUENCY_UNCERTAINTY, load_wheel
    rig = load_wheel('two_disk_rig')
    u = {round(m.frequency_hz): m.frequency_uncertainty for m in rig.modes}
    # hammer-measured modes carry their own; FEA-only ones none (the prediction's 2 % default)
    assert u[531] == u[1138] == u[2046] == 0.005
    assert u[2544] is None and DEFAULT_FREQUENCY_UNCERTAINTY == 0.02
    bad = {'name': 'w', 'diameter_m': 0.9, 'modes': [
        {'family': 'axial', 'n': 2, 'frequency_hz': 500.0, 'damping_ratio': 1e-4, 'phi_lateral': 0.1,
         'frequency_uncertainty': 0.5}]}
    with pytest.raises(ParameterError, match=r'wheel\.modes\[0\]\.frequency_uncertainty'):
        load_wheel(bad)
