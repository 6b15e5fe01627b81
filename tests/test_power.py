"""Power: panels, battery and the analytic orbit-average energy balance (cubesat_env.power).

References independent of the model: the closed-form eclipse fraction of a circular orbit
(cylindrical shadow) against the eclipse model sampled over the orbit; Cauchy's mean projected
area against scipy's uniformly random rotations; the battery's energy bookkeeping against the
piecewise-constant closed form.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from cubesat_env.config import ConfigError
from cubesat_env.constants import AU_M, R_EARTH_EQ_M
from cubesat_env.eclipse import shadow_fraction
from cubesat_env.envs.spec import resolve
from cubesat_env.power import (
    WH_J,
    BatteryConfig,
    PowerConfig,
    SolarPanel,
    battery_step,
    battery_step_k,
    critical_beta_rad,
    eclipse_fraction_circular,
    mean_tumbling_area_m2,
    power_step_batch,
    solar_flux_w_m2,
    solar_power,
)
from cubesat_env.radiation import SOLAR_IRRADIANCE_1AU_W_M2 as S0

N_ORBIT = 20000  # samples per orbit (midpoint rule in the argument of latitude)


def _orbit(alt_m: float, beta_rad: float, n: int = N_ORBIT):
    """Circular orbit in the x-y plane sampled at equal times; the Sun at 1 AU, beta above
    the plane."""
    u = (np.arange(n) + 0.5) * 2 * np.pi / n
    a = R_EARTH_EQ_M + alt_m
    r = a * np.stack([np.cos(u), np.sin(u), np.zeros(n)], axis=-1)
    sun = AU_M * np.array([math.cos(beta_rad), 0.0, math.sin(beta_rad)])
    return r, np.broadcast_to(sun, r.shape)


def _one_panel(area=0.05, eff=0.3, normal=(0.0, 0.0, 1.0), **battery):
    b = dict(capacity_wh=40.0, charge_efficiency=0.93, discharge_efficiency=0.9,
             initial_soc=0.5)
    b.update(battery)
    return PowerConfig((SolarPanel(area, normal, eff),), BatteryConfig(**b), 0.0)


@pytest.mark.parametrize("alt_km", [400.0, 500.0, 800.0])
@pytest.mark.parametrize("beta_deg", [0.0, 30.0, 60.0])
def test_sun_pointing_orbit_average_matches_closed_form(alt_km, beta_deg):
    """Panel normal on the Sun: mean generated power = S0 A eta (1 - f(beta)). The sampled
    step function errs by at most one sample at each of the two shadow edges (2 / N)."""
    cfg = _one_panel()
    r, sun = _orbit(alt_km * 1e3, math.radians(beta_deg))
    nu = shadow_fraction(r, sun, "cylindrical")
    p = solar_power(cfg, np.broadcast_to([0.0, 0.0, 1.0], r.shape), S0, nu)
    f = eclipse_fraction_circular(alt_km * 1e3, math.radians(beta_deg))
    p_ref = S0 * 0.05 * 0.3 * (1 - f)
    assert abs(p.mean() - p_ref) <= 2.0 / N_ORBIT * S0 * 0.05 * 0.3 + 1e-12 * p_ref
    # the conical model differs from the cylinder only inside its penumbra
    nu_c = shadow_fraction(r, sun, "conical")
    n_pen = np.count_nonzero((nu_c > 0) & (nu_c < 1))
    assert n_pen > 0 or f == 0.0
    assert abs(nu_c.mean() - (1 - f)) <= (n_pen + 2) / N_ORBIT


def test_eclipse_season_beta_sweep():
    """Beta sweep at 500 km: the sampled cylindrical shadow follows the closed form, and the
    orbits above the critical beta (asin(R / (R + h)) = 68.0 deg) are in full sun."""
    alt = 500e3
    b_crit = critical_beta_rad(alt)
    assert math.degrees(b_crit) == pytest.approx(68.0, abs=0.05)
    for beta_deg in np.linspace(0.0, 89.0, 41):
        beta = math.radians(beta_deg)
        nu = shadow_fraction(*_orbit(alt, beta, 5000), "cylindrical")
        f = eclipse_fraction_circular(alt, beta)
        assert abs((1 - nu.mean()) - f) <= 2.0 / 5000
        if beta > b_crit + math.radians(0.5):
            assert f == 0.0 and nu.min() == 1.0
        elif beta < b_crit - math.radians(0.5):
            assert f > 0.0 and nu.min() == 0.0


def test_eclipse_fraction_literature_value():
    """500 km, beta = 0: 35.8 min of shadow in a 94.6-min orbit (f = 0.378)."""
    f = eclipse_fraction_circular(500e3, 0.0)
    t_orbit_min = 2 * math.pi * math.sqrt((R_EARTH_EQ_M + 500e3) ** 3 / 3.986004418e14) / 60
    assert f * t_orbit_min == pytest.approx(35.77, abs=0.02)


@pytest.mark.parametrize("sc", ["1U", "3U", "6U"])
def test_tumbling_mean_power_is_quarter_of_cell_area(sc):
    """Uniformly tumbling (Sun direction uniform on the sphere in body axes): mean power =
    S0 sum(eta A) / 4 (Cauchy, and exactly so facet by facet with self-shadowing ignored);
    tolerance 5 standard errors of the Monte Carlo mean."""
    cfg = resolve("detumble", spacecraft=sc).spacecraft.power
    rot = Rotation.random(200_000, random_state=np.random.default_rng(20))
    sun_b = rot.apply([1.0, 0.0, 0.0])
    sun_b /= np.linalg.norm(sun_b, axis=-1, keepdims=True)
    p = solar_power(cfg, sun_b)
    ref = S0 * mean_tumbling_area_m2(cfg)
    assert abs(p.mean() - ref) <= 5 * p.std() / math.sqrt(p.size)


def test_orbit_energy_balance_sun_pointing():
    """One orbit Sun-pointing with a constant load below the generated power: the stored
    energy changes by eta_c (P - L) T (1 - f) - L T f / eta_d; the stepped battery errs by at
    most one step at each shadow edge."""
    alt, beta = 500e3, math.radians(20.0)
    cfg = _one_panel(max_charge_power_w=1e3, max_discharge_power_w=1e3)
    b = cfg.battery
    t_orbit = 2 * math.pi * math.sqrt((R_EARTH_EQ_M + alt) ** 3 / 3.986004418e14)
    n = 4000
    dt = t_orbit / n
    r, sun = _orbit(alt, beta, n)
    nu = shadow_fraction(r, sun, "cylindrical")
    gen = solar_power(cfg, np.broadcast_to([0.0, 0.0, 1.0], r.shape), S0, nu)
    load = 9.0
    e0 = e = b.initial_soc * b.capacity_j
    for k in range(n):
        e, _, spilled, unmet = battery_step_k(e, gen[k], load, dt, b.charge_efficiency,
                                              b.discharge_efficiency, b.max_charge_power_w,
                                              b.max_discharge_power_w, 0.0, b.capacity_j)
        assert spilled == 0.0 and unmet == 0.0
    f = eclipse_fraction_circular(alt, beta)
    p = S0 * 0.05 * 0.3
    ref = b.charge_efficiency * (p - load) * t_orbit * (1 - f) \
        - load * t_orbit * f / b.discharge_efficiency
    step_err = 2 * dt * (b.charge_efficiency * (p - load) + load / b.discharge_efficiency)
    assert abs((e - e0) - ref) <= step_err
    assert ref > 0.1 * e0  # a positive budget: 20.4 W generated in sun against a 9 W load


def test_battery_limits_and_bookkeeping():
    """Charge limit, the full and the empty battery: energy in = stored / eta_c + spilled,
    load = delivered + unmet."""
    cfg = _one_panel(capacity_wh=1.0, max_charge_power_w=5.0, max_discharge_power_w=4.0,
                     soc_min=0.2, soc_max=0.9, initial_soc=0.5)
    b = cfg.battery
    c = b.capacity_j
    assert c == WH_J
    # charge-limited: 20 W net, 5 W accepted
    r = battery_step(cfg, 0.5 * c, 25.0, 5.0, 10.0)
    assert r["energy_j"] == pytest.approx(0.5 * c + 0.93 * 5.0 * 10.0, rel=1e-15)
    assert r["spilled_j"] == pytest.approx(15.0 * 10.0, rel=1e-15)
    assert r["battery_w"] == pytest.approx(0.93 * 5.0, rel=1e-15)
    # full: stops at soc_max, the rest is shunted
    r = battery_step(cfg, 0.89 * c, 10.0, 0.0, 100.0)
    assert r["soc"] == pytest.approx(0.9, rel=1e-15)
    assert r["spilled_j"] == pytest.approx(1000.0 - 0.01 * c / 0.93, rel=1e-12)
    # empty: stops at soc_min, the load not met is reported
    r = battery_step(cfg, 0.21 * c, 0.0, 3.0, 100.0)
    assert r["soc"] == pytest.approx(0.2, rel=1e-15)
    assert r["unmet_j"] == pytest.approx(300.0 - 0.01 * c * 0.9, rel=1e-12)
    # discharge limit: a 6 W load gets 4 W
    r = battery_step(cfg, 0.5 * c, 0.0, 6.0, 1.0)
    assert r["unmet_j"] == pytest.approx(2.0, rel=1e-15)
    assert r["battery_w"] == pytest.approx(-4.0 / 0.9, rel=1e-15)


def test_batch_kernel_equals_lane_calls():
    cfg = resolve("detumble", spacecraft="3U").spacecraft.power
    b = cfg.battery
    gen = np.random.default_rng(3)
    n = 16
    sun_b = gen.normal(size=(n, 3))
    sun_b /= np.linalg.norm(sun_b, axis=-1, keepdims=True)
    flux, nu, load = np.full(n, S0), gen.uniform(0, 1, n), gen.uniform(0, 30, n)
    energy = gen.uniform(0.2, 1.0, n) * b.capacity_j
    e0 = energy.copy()
    out = [np.empty(n) for _ in range(4)]
    power_step_batch(cfg.normal_b, cfg.area_eff_m2, sun_b, flux, nu, load, 1.0,
                     b.charge_efficiency, b.discharge_efficiency, b.max_charge_power_w,
                     b.max_discharge_power_w, b.soc_min * b.capacity_j, b.capacity_j, energy,
                     *out)
    g = solar_power(cfg, sun_b, flux, nu)
    np.testing.assert_array_equal(out[0], g)
    r = battery_step(cfg, e0, g, load, 1.0)
    np.testing.assert_array_equal(energy, r["energy_j"])


def test_solar_flux_inverse_square():
    r = np.array([7e6, 0, 0])
    sun = np.array([AU_M, 0, 0])
    assert solar_flux_w_m2(r, sun) == pytest.approx(S0 * (AU_M / (AU_M - 7e6)) ** 2, rel=1e-14)


def test_shipped_figures():
    """The shipped spacecraft Sun-pointing on +z: 1U 2.3 W, 3U 18.4 W, 6U 46.0 W."""
    for sc, watts in (("1U", 2.30), ("3U", 18.40), ("6U", 46.00)):
        cfg = resolve("detumble", spacecraft=sc).spacecraft.power
        assert solar_power(cfg, [0.0, 0.0, 1.0]) == pytest.approx(watts, abs=0.005)


@pytest.mark.parametrize("override, key", [
    ({"battery": {"capacity_wh": -1.0}}, "spacecraft.power.battery.capacity_wh"),
    ({"battery": {"soc_min": 1.0}}, "spacecraft.power.battery.soc_min"),
    ({"battery": {"initial_soc": 0.1}}, "spacecraft.power.battery.initial_soc"),
    ({"battery": {"charge_efficiency": 1.5}}, "spacecraft.power.battery.charge_efficiency"),
    ({"battery": {"capacity": 3.0}}, "spacecraft.power.battery"),
    ({"battery": {"capacity_wh": 1e9}}, "spacecraft.power.battery.capacity_wh"),
    ({"base_load_w": -2.0}, "spacecraft.power.base_load_w"),
    ({"panels": []}, "spacecraft.power.panels"),
    ({"panels": [{"area_m2": 0.01, "normal_b": [1, 1, 0], "efficiency": 0.3}]},
     "spacecraft.power.panels[0].normal_b"),
    ({"panels": [{"area_m2": 0.01, "normal_b": [1, 0, 0], "efficiency": 0.9}]},
     "spacecraft.power.panels[0].efficiency"),
    ({"panels": [{"area_m2": 0.01, "normal_b": [1, 0, 0]}]}, "spacecraft.power.panels[0]"),
    ({"panel": []}, "spacecraft.power"),
])
def test_config_errors_name_the_key(override, key):
    with pytest.raises(ConfigError) as e:
        resolve("detumble", spacecraft="3U", overrides={"spacecraft": {"power": override}})
    msg = str(e.value)
    assert f"{key}:" in msg or f"{key}[" in msg, msg
    assert "3U.yaml" in msg or "<kwargs>" in msg
