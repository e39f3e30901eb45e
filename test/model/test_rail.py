"""Rail point mobility against independent closed forms and numerical integrals."""
from __future__ import annotations

import dataclasses
import time
import warnings

import numpy as np
import pytest
from scipy.integrate import quad

from squeal_ros.model import presets, rail
from squeal_ros.model.rail import Rail, RailSection, RailSupport, load_rail, point_mobility, point_receptance
from squeal_ros.validation import ParameterError

TWO_PI = 2.0 * np.pi
BEAMS = ('timoshenko', 'euler_bernoulli')
DIRECTIONS = ('vertical', 'lateral')
RAIL_PRESETS = [name for name in presets.available('rails') if name != 'rigid']


@pytest.fixture(scope='module')
def uic60() -> Rail:
    return load_rail({'preset': 'uic60_medium'})


def _beam_terms(omega, section, support, direction):
    """Complex EI, kappa G A, rho I omega^2 and k_f - m' omega^2 written out again."""
    damp = 1.0 + 1j * section.loss_factor
    inertia = section.second_moment_vertical_m4 if direction == 'vertical' else section.second_moment_lateral_m4
    kappa = section.shear_coefficient_vertical if direction == 'vertical' else section.shear_coefficient_lateral
    ei = section.youngs_modulus_pa * inertia * damp
    shear = kappa * section.shear_modulus_pa * section.area_m2 * damp
    rot = section.density_kg_m3 * inertia * omega**2
    if direction == 'vertical':
        k_p, k_b = support.pad_stiffness_vertical_n_m2, support.ballast_stiffness_vertical_n_m2
    else:
        k_p, k_b = support.pad_stiffness_lateral_n_m2, support.ballast_stiffness_lateral_n_m2
    k_p = k_p * (1 + 1j * support.pad_loss_factor)
    k_b = k_b * (1 + 1j * support.ballast_loss_factor)
    # Support as a condensed 2-dof dynamic stiffness: rail seat / sleeper.
    k_f = k_p - k_p**2 / (k_p + k_b - support.sleeper_mass_kg_m * omega**2)
    dyn = k_f - section.density_kg_m3 * section.area_m2 * omega**2
    return ei, shear, rot, dyn


def _wavenumber_integral(omega, section, support, direction, beam):
    """Receptance (1/2pi) int W(k) dk by adaptive quadrature (no closed form)."""
    ei, shear, rot, dyn = _beam_terms(omega, section, support, direction)
    if beam == 'timoshenko':
        coeffs = [shear * ei, 0, ei * dyn - shear * rot, 0, dyn * (shear - rot)]

        def integrand(k):
            return (ei * k * k + shear - rot) / np.polyval(coeffs, k)
    else:
        coeffs = [ei, 0, 0, 0, dyn]

        def integrand(k):
            return 1.0 / np.polyval(coeffs, k)
    # Lightly damped propagating waves make sharp peaks near Re k_j: split there
    # (once per +-k pair: two breakpoints 1e-14 apart upset quad).
    peaks = sorted({float(f'{abs(root.real):.9g}') for root in np.roots(coeffs)} - {0.0})
    k_max = 4.0 * max(peaks)
    total = 0j
    with warnings.catch_warnings():
        warnings.simplefilter('ignore')
        for part, unit in ((np.real, 1.0), (np.imag, 1j)):
            head = quad(lambda k: part(integrand(k)), 0.0, k_max, points=peaks, limit=2000, epsabs=0, epsrel=1e-11)[0]
            # Tail k > k_max mapped to t = 1/k in (0, 1/k_max].
            tail = quad(lambda t: part(integrand(1.0 / t)) / t**2, 0.0, 1.0 / k_max, epsabs=0, epsrel=1e-11)[0]
            total += unit * (head + tail)
    return total / np.pi  # even integrand: (1/2pi) * 2 * int_0^inf


def _ode_receptance(omega, section, support, direction, beam):
    """Receptance from the spatial solution for x > 0 and the conditions at the load.

    EB: w = sum A_j exp(-l_j x), w'(0) = 0, E I w'''(0+) = F/2.
    Timoshenko: psi_j = r_j w_j, psi(0) = 0, kappa G A (w' - psi)(0+) = -F/2.
    """
    ei, shear, rot, dyn = _beam_terms(omega, section, support, direction)
    if beam == 'euler_bernoulli':
        lam = np.roots([ei, 0, 0, 0, dyn])
        lam = lam[lam.real > 0]
        mat = np.array([-lam, -lam**3])
        rhs = np.array([0.0, 0.5 / ei])
    else:
        # det [[dyn - s l^2, -s l], [s l, s - rho I w^2 - EI l^2]] = 0, a quartic in l.
        lam = np.roots([shear * ei, 0, -(shear * (shear - rot) + ei * dyn) + shear**2, 0, dyn * (shear - rot)])
        lam = lam[lam.real > 0]
        ratio = -shear * lam / (shear - rot - ei * lam**2)
        mat = np.array([ratio, shear * (-lam - ratio)])
        rhs = np.array([0.0, -0.5])
    assert lam.size == 2
    amp = np.linalg.solve(mat, rhs)
    return amp.sum()


def _winkler(section: RailSection, pad_n_m2: float, loss: float = 0.0) -> RailSupport:
    """Single-layer support: negligible sleeper mass on a very stiff ballast."""
    return RailSupport(pad_n_m2, pad_n_m2, loss, 1e-9, 1e15, 1e15, 0.0)


# --- Euler-Bernoulli against textbook Winkler results ----------------------

def test_static_deflection_matches_winkler_point_load(uic60):
    """w = F / (8 E I beta^3), beta = (k / 4 E I)^(1/4) (Hetenyi; Thompson 2009 ch. 3)."""
    section = dataclasses.replace(uic60.section, loss_factor=0.0)
    k = 2.0e8
    for direction, inertia in (('vertical', section.second_moment_vertical_m4),
                               ('lateral', section.second_moment_lateral_m4)):
        ei = section.youngs_modulus_pa * inertia
        beta = (k / (4 * ei)) ** 0.25
        omega = 1e-3
        alpha = point_mobility(omega, section, _winkler(section, k), direction, 'euler_bernoulli') / (1j * omega)
        assert alpha.real == pytest.approx(1.0 / (8 * ei * beta**3), rel=1e-6)
        assert abs(alpha.imag) < 1e-9 * alpha.real


def test_dynamic_winkler_matches_ode_solution(uic60):
    """Damped Winkler beam, below and above the cut-on frequency sqrt(k/m')/(2 pi) ~ 290 Hz."""
    support = _winkler(uic60.section, 2.0e8, loss=0.2)
    for f in (5.0, 100.0, 290.0, 600.0, 3000.0):
        omega = TWO_PI * f
        for direction in DIRECTIONS:
            got = point_receptance(omega, uic60.section, support, direction, 'euler_bernoulli')
            want = _ode_receptance(omega, uic60.section, support, direction, 'euler_bernoulli')
            assert got == pytest.approx(want, rel=1e-9), (f, direction)


def test_timoshenko_matches_ode_solution(uic60):
    """Two-layer support, including above the second Timoshenko cut-off (~5 kHz vertical)."""
    for f in (1.0, 120.0, 560.0, 2000.0, 7000.0, 15000.0):
        omega = TWO_PI * f
        for direction in DIRECTIONS:
            got = point_receptance(omega, uic60.section, uic60.support, direction, 'timoshenko')
            want = _ode_receptance(omega, uic60.section, uic60.support, direction, 'timoshenko')
            assert got == pytest.approx(want, rel=1e-8), (f, direction)


@pytest.mark.parametrize('beam', BEAMS)
@pytest.mark.parametrize('direction', DIRECTIONS)
def test_closed_form_equals_wavenumber_integral(uic60, beam, direction):
    """Numerical inverse Fourier transform over wavenumber equals the closed form."""
    for f in (2.0, 119.0, 559.0, 1500.0, 6000.0, 18000.0):
        omega = TWO_PI * f
        got = point_receptance(omega, uic60.section, uic60.support, direction, beam)
        want = _wavenumber_integral(omega, uic60.section, uic60.support, direction, beam)
        assert abs(got - want) <= 1e-8 * abs(want), (f, got, want)


def test_free_beam_high_frequency_asymptote(uic60):
    """Y -> (1 - i) / (4 m' c_B), c_B = (E I omega^2 / m')^(1/4), for exp(i omega t).

    The foundation correction falls as k_f / (m' omega^2), i.e. as f^-2.
    """
    section = dataclasses.replace(uic60.section, loss_factor=0.0)
    m = section.mass_per_length_kg_m
    errors = []
    for f in (10000.0, 20000.0):
        omega = TWO_PI * f
        ei = section.youngs_modulus_pa * section.second_moment_vertical_m4
        free = (1 - 1j) / (4 * m * (ei * omega**2 / m) ** 0.25)
        got = point_mobility(omega, section, uic60.support, 'vertical', 'euler_bernoulli')
        errors.append(abs(got / free - 1))
    assert errors[0] < 3e-3
    assert errors[1] < 6e-4
    assert errors[0] / errors[1] == pytest.approx(4.0, rel=0.05)


# --- Timoshenko against Euler-Bernoulli ------------------------------------

@pytest.mark.parametrize('direction', DIRECTIONS)
def test_timoshenko_tends_to_eb_without_shear_flexibility(uic60, direction):
    """With kappa G A -> inf only rotary inertia remains: < 1 % below 300 Hz."""
    stiff = dataclasses.replace(uic60.section, shear_modulus_pa=1e4 * uic60.section.youngs_modulus_pa,
                                shear_coefficient_vertical=1.0, shear_coefficient_lateral=1.0)
    omega = TWO_PI * np.geomspace(1.0, 300.0, 400)
    ratio = point_mobility(omega, stiff, uic60.support, direction, 'timoshenko') \
        / point_mobility(omega, stiff, uic60.support, direction, 'euler_bernoulli')
    assert np.abs(ratio - 1).max() < 0.01


@pytest.mark.parametrize('name', RAIL_PRESETS)
def test_timoshenko_more_flexible_and_departs_at_high_frequency(name):
    """|Y_T| > |Y_EB| everywhere; well apart in vertical bending above 2 kHz.

    Shear deflection under the point load already makes the real rail about
    2 % (lateral) to 10 % (vertical) more flexible at low frequency.
    """
    r = load_rail({'preset': name})
    f = np.geomspace(1.0, 20000.0, 1500)
    ratio = {d: np.abs(point_mobility(TWO_PI * f, r.section, r.support, d, 'timoshenko')
                       / point_mobility(TWO_PI * f, r.section, r.support, d, 'euler_bernoulli')) for d in DIRECTIONS}
    for d in DIRECTIONS:
        assert ratio[d].min() > 1.0
    assert ratio['vertical'][f < 10].max() < 1.12
    assert ratio['vertical'][f > 2000].min() > 1.2
    assert ratio['vertical'][-1] > 3.5  # ~4.4 at 20 kHz: beyond the shear cut-off
    assert ratio['lateral'][f < 10].max() < 1.03
    assert ratio['lateral'][-1] > 1.3


# --- Passivity, resonances, support ----------------------------------------

@pytest.mark.parametrize('name', RAIL_PRESETS)
def test_passive_every_preset(name):
    r = load_rail({'preset': name})
    omega = TWO_PI * np.geomspace(1.0, 20000.0, 3000)
    for beam in BEAMS:
        y = Rail(r.section, r.support, beam).mobility_vl(omega)
        for i in range(2):
            assert (y[:, i, i].real > 0).all(), (name, beam, i)
        assert (y[:, 0, 1] == 0).all() and (y[:, 1, 0] == 0).all()


def test_zero_damping_is_the_limit_of_vanishing_damping(uic60):
    """No loss at all gives the outgoing-wave limit (branch choice), finite and passive."""
    omega = TWO_PI * np.geomspace(1.0, 20000.0, 2000)

    def undamped(eta):
        return (dataclasses.replace(uic60.section, loss_factor=eta),
                dataclasses.replace(uic60.support, pad_loss_factor=eta, ballast_loss_factor=eta))
    for beam in BEAMS:
        for d in DIRECTIONS:
            y0 = point_mobility(omega, *undamped(0.0), d, beam)
            y1 = point_mobility(omega, *undamped(1e-9), d, beam)
            assert np.all(np.abs(y0 - y1) < 1e-3 * np.abs(y1))
            assert np.all(y0.real > -1e-12 * np.abs(y0))


@pytest.mark.parametrize('direction', DIRECTIONS)
def test_track_resonances_where_the_masses_and_springs_put_them(uic60, direction):
    """Peaks of |Y|: sleeper on ballast (rail and sleeper in phase) and rail on pads.

    Lightly damped, the peaks sit at the k = 0 cut-on frequencies, i.e. the
    eigenfrequencies of the rail mass and sleeper mass on pad and ballast
    springs, and near the one-spring estimates sqrt(k_b/(m_r+m_s)), sqrt(k_p/m_r).
    """
    section = dataclasses.replace(uic60.section, loss_factor=0.005)
    support = dataclasses.replace(uic60.support, pad_loss_factor=0.02, ballast_loss_factor=0.02)
    lateral = direction == 'lateral'
    k_p = support.pad_stiffness_lateral_n_m2 if lateral else support.pad_stiffness_vertical_n_m2
    k_b = support.ballast_stiffness_lateral_n_m2 if lateral else support.ballast_stiffness_vertical_n_m2
    m_r, m_s = section.mass_per_length_kg_m, support.sleeper_mass_kg_m
    stiffness = np.array([[k_p, -k_p], [-k_p, k_p + k_b]])
    two_dof = np.sqrt(np.sort(np.linalg.eigvals(stiffness / np.array([[m_r], [m_s]])).real)) / TWO_PI
    f = np.geomspace(20.0, 3000.0, 60000)
    for beam in BEAMS:
        mag = np.abs(point_mobility(TWO_PI * f, section, support, direction, beam))
        inner = (mag[1:-1] > mag[:-2]) & (mag[1:-1] > mag[2:])
        peaks = f[1:-1][inner]
        assert peaks.size == 2, peaks
        np.testing.assert_allclose(peaks, two_dof, rtol=0.01)
        estimates = [np.sqrt(k_b / (m_r + m_s)) / TWO_PI, np.sqrt(k_p / m_r) / TWO_PI]
        np.testing.assert_allclose(peaks, estimates, rtol=0.15)


def test_support_stiffness_limits(uic60):
    s = uic60.support
    k_p, k_b, m_s = s.pad_stiffness_vertical_n_m2, s.ballast_stiffness_vertical_n_m2, s.sleeper_mass_kg_m
    cp, cb = k_p * (1 + 1j * s.pad_loss_factor), k_b * (1 + 1j * s.ballast_loss_factor)
    # Static: pad and ballast springs in series.
    assert s.stiffness_per_length(0.0, 'vertical') == pytest.approx(cp * cb / (cp + cb), rel=1e-12)
    # Far above the sleeper resonance the sleeper is blocked: the pad alone.
    assert s.stiffness_per_length(TWO_PI * 1e5, 'vertical') == pytest.approx(cp, rel=1e-3)
    # Undamped: zero support stiffness where the sleeper resonates on the ballast.
    und = dataclasses.replace(s, pad_loss_factor=0.0, ballast_loss_factor=0.0)
    assert abs(und.stiffness_per_length(np.sqrt(k_b / m_s), 'vertical')) < 1e-6 * k_p
    # Passive: Im k_f >= 0 at every frequency.
    omega = TWO_PI * np.geomspace(1, 2e4, 500)
    for d in DIRECTIONS:
        assert (s.stiffness_per_length(omega, d).imag > 0).all()


# --- API: shapes, rigid, complex omega, speed ------------------------------

def test_mobility_vl_shape_and_diagonal(uic60):
    omega = TWO_PI * np.array([[100.0, 200.0, 300.0], [1e3, 2e3, 3e3]])
    y = uic60.mobility_vl(omega)
    assert y.shape == (2, 3, 2, 2) and y.dtype == complex
    np.testing.assert_array_equal(y[..., 0, 0], uic60.point_mobility(omega, 'vertical'))
    np.testing.assert_array_equal(y[..., 1, 1], point_mobility(omega, uic60.section, uic60.support, 'lateral'))
    assert uic60.mobility_vl(TWO_PI * 500.0).shape == (2, 2)
    # The lateral rail (I_lat ~ I_v / 6) is more mobile than the vertical at low frequency.
    assert abs(y[0, 0, 1, 1]) > abs(y[0, 0, 0, 0])


def test_rigid_rail_has_zero_mobility():
    r = load_rail(presets.find('rails', 'rigid'))
    assert r.beam == 'rigid' and r.section is None
    y = r.mobility_vl(TWO_PI * np.linspace(1, 1e4, 7))
    assert y.shape == (7, 2, 2) and not y.any()
    # A preset turned rigid keeps its data but moves no more.
    assert not load_rail({'preset': 'uic60_medium', 'beam': 'rigid'}).mobility_vl(1000.0).any()


def test_complex_omega_is_analytic(uic60):
    """Complex omega continues the function analytically: Cauchy-Riemann by finite differences."""
    omega, h = TWO_PI * 800.0, 1e-2
    for beam in BEAMS:
        def y(w):
            return point_mobility(w, uic60.section, uic60.support, 'vertical', beam)
        f0 = y(omega)
        along_real = (y(omega + h) - f0) / h
        along_imag = (y(omega + 1j * h) - f0) / (1j * h)
        assert along_imag == pytest.approx(along_real, rel=1e-4)
        assert y(omega + 0j) == pytest.approx(f0, rel=1e-14)


def test_ten_thousand_frequencies_are_fast(uic60):
    """Vectorised: the bench measures ~2-5 ms; a Python loop would take > 100 ms."""
    omega = TWO_PI * np.linspace(1.0, 20000.0, 10000)
    uic60.mobility_vl(omega)
    best = min(_timed(lambda: uic60.mobility_vl(omega)) for _ in range(5))
    assert best < 0.025


def _timed(fn) -> float:
    start = time.perf_counter()
    fn()
    return time.perf_counter() - start


# --- Presets and loading ---------------------------------------------------

def test_presets_section_data_and_per_length_support():
    r60 = load_rail({'preset': 'uic60_medium'})
    r54 = load_rail({'preset': 'uic54_medium'})
    assert r60.section.mass_per_length_kg_m == pytest.approx(60.2, rel=2e-3)
    assert r54.section.mass_per_length_kg_m == pytest.approx(54.4, rel=2e-3)
    pads = {name: load_rail({'preset': f'uic60_{name}'}).support.pad_stiffness_vertical_n_m2 * 0.6
            for name in ('soft', 'medium', 'stiff')}
    assert pads == pytest.approx({'soft': 120e6, 'medium': 350e6, 'stiff': 1000e6}, rel=1e-4)
    assert r60.support.sleeper_mass_kg_m * 0.6 == pytest.approx(140.0, rel=1e-3)


def test_rodel_metro_is_uic54_on_medium_pads():
    rodel = load_rail(presets.find('rails', 'rodel_metro'))
    base = load_rail({'preset': 'uic54_medium'})
    assert rodel.name == 'rodel_metro' and rodel.beam == 'timoshenko'
    assert rodel.section == base.section and rodel.support == base.support


def test_embedded_support_is_softer_and_more_damped():
    emb = load_rail({'preset': 'embedded'}).support
    med = load_rail({'preset': 'uic54_medium'}).support
    assert 0.3 <= emb.pad_loss_factor <= 0.5
    assert emb.pad_stiffness_vertical_n_m2 < med.pad_stiffness_vertical_n_m2


def test_preset_with_overrides_merges_key_by_key(tmp_path):
    r = load_rail({'preset': 'uic60_medium', 'name': 'damped', 'support': {'pad_loss_factor': 0.4}})
    base = load_rail({'preset': 'uic60_medium'})
    assert r.name == 'damped'
    assert r.support == dataclasses.replace(base.support, pad_loss_factor=0.4)
    assert r.section == base.section
    path = tmp_path / 'my_track.yaml'
    path.write_text('preset: uic54_soft\nbeam: euler_bernoulli\n')
    from_file = load_rail(path)
    assert from_file.beam == 'euler_bernoulli' and from_file.section.name == 'UIC54'


def test_full_mapping_round_trip(uic60):
    data = {'name': 'x', 'beam': 'euler_bernoulli',
            'section': dataclasses.asdict(uic60.section), 'support': dataclasses.asdict(uic60.support)}
    r = load_rail(data)
    assert r == Rail(uic60.section, uic60.support, 'euler_bernoulli', 'x')


def test_config_dir_and_find():
    assert (presets.config_dir() / 'rails' / 'uic60_medium.yaml').is_file()
    assert presets.find('rails', 'uic60_medium').name == 'uic60_medium.yaml'
    for bad in ('uic61_medium', '../rails/uic60_medium', ''):
        with pytest.raises(ParameterError) as err:
            presets.find('rails', bad, 'rail.preset')
        assert err.value.field == 'rail.preset' and 'uic60_medium' in err.value.allowed


# --- Validation names the field --------------------------------------------

@pytest.mark.parametrize(('key', 'value'), [
    ('youngs_modulus_pa', -2.1e11), ('youngs_modulus_pa', float('nan')), ('density_kg_m3', 0.0),
    ('area_m2', '7.67e-3'), ('second_moment_lateral_m4', float('inf')), ('shear_coefficient_vertical', 1.5),
    ('loss_factor', 1.0), ('loss_factor', -0.01), ('shear_modulus_pa', 5.0e10), ('name', ''),
])
def test_bad_section_field_is_named(uic60, key, value):
    data = {'preset': 'uic60_medium', 'section': {key: value}}
    with pytest.raises(ParameterError) as err:
        load_rail(data)
    assert err.value.field == f'rail.section.{key}'
    assert err.value.value == value or value != value  # NaN is not equal to itself


@pytest.mark.parametrize(('key', 'value'), [
    ('pad_stiffness_vertical_n_m2', 0.0), ('pad_stiffness_lateral_n_m2', -1.0), ('pad_loss_factor', 1.0),
    ('sleeper_mass_kg_m', -233.0), ('ballast_stiffness_vertical_n_m2', True), ('ballast_loss_factor', 2.5),
    ('ballast_stiffness_lateral_n_m2', None),
])
def test_bad_support_field_is_named(key, value):
    with pytest.raises(ParameterError) as err:
        load_rail({'preset': 'uic54_soft', 'support': {key: value}})
    assert err.value.field == f'rail.support.{key}'
    assert key in str(err.value)


def test_unknown_missing_and_bad_keys(uic60):
    with pytest.raises(ParameterError) as err:
        load_rail({'preset': 'uic60_medium', 'support': {'pad_loss_factr': 0.3}})
    assert err.value.field == 'rail.support.pad_loss_factr' and 'pad_loss_factor' in err.value.allowed
    with pytest.raises(ParameterError) as err:
        load_rail({'preset': 'uic60_medium', 'gauge': 1.435})
    assert err.value.field == 'rail.gauge'
    section = dataclasses.asdict(uic60.section)
    del section['area_m2']
    with pytest.raises(ParameterError) as err:
        load_rail({'beam': 'timoshenko', 'section': section, 'support': dataclasses.asdict(uic60.support)})
    assert err.value.field == 'rail.section.area_m2' and err.value.value is None
    with pytest.raises(ParameterError) as err:
        load_rail({'beam': 'timoshenko', 'section': dataclasses.asdict(uic60.section)}, field='scenario.rail')
    assert err.value.field == 'scenario.rail.support'
    with pytest.raises(ParameterError) as err:
        load_rail({'preset': 'uic60_medium', 'beam': 'winkler'})
    assert err.value.field == 'rail.beam' and 'timoshenko' in err.value.allowed
    with pytest.raises(ParameterError) as err:
        load_rail({'preset': 'uic60_medum'})
    assert err.value.field == 'rail.preset'
    with pytest.raises(ParameterError) as err:
        load_rail(42)
    assert err.value.field == 'rail'


def test_yaml_float_without_dot_is_a_float(tmp_path):
    """2.1e11 (no dot, no exponent sign) is a float, as an engineer writes it (YAML 1.2), not a string."""
    path = tmp_path / 'steel.yaml'
    path.write_text('preset: uic60_medium\nsection:\n  youngs_modulus_pa: 1.9e11\n')
    rail = load_rail(path)
    assert rail.section.youngs_modulus_pa == 1.9e11
    # the override merged into the preset's section: every other section value is the preset's
    base = load_rail({'preset': 'uic60_medium'})
    assert rail.section.density_kg_m3 == base.section.density_kg_m3
    with pytest.raises(ParameterError) as err:
        load_rail(tmp_path / 'missing.yaml')
    assert err.value.field == 'rail'


def test_dataclass_and_argument_validation(uic60):
    with pytest.raises(ParameterError) as err:
        Rail(None, uic60.support, 'timoshenko')
    assert err.value.field == 'section'
    with pytest.raises(ParameterError) as err:
        RailSupport(1e8, 1e8, 0.2, 0.0, 1e8, 1e8, 1.0)
    assert err.value.field == 'sleeper_mass_kg_m'
    for bad in (-1.0, np.nan, [1.0, np.inf]):
        with pytest.raises(ParameterError) as err:
            uic60.mobility_vl(bad)
        assert err.value.field == 'omega'
    with pytest.raises(ParameterError) as err:
        uic60.point_mobility(100.0, 'longitudinal')
    assert err.value.field == 'direction'
    with pytest.raises(ParameterError) as err:
        point_receptance(100.0, uic60.section, uic60.support, 'vertical', 'pasternak')
    assert err.value.field == 'beam'
    assert rail.MAX_BALLAST_LOSS_FACTOR >= 1.0  # TWINS-type ballast loss factor 1.0 must load
