"""Eight-axle locomotive plant, eqs (1)-(4) of the paper, integrated between control instants.

State: motor speed omega_m[i] [rad/s] of each driven axle i, train speed v_t [m/s] and
distance travelled x [m]. Input: motor torque T_m[i] [N m], held constant over a control
period (zero-order hold, as a traction converter's torque reference is).

    J_m d omega_m/dt = T_m - T_L,          T_L = mu_i(v_s, v_t) W_i g r / R_g        (motor shaft)
    v_d = omega_m r / R_g,                 v_s = v_d - v_t
    M dv_t/dt = sum_i mu_i W_i g - F_d(v_t)
    F_d = (l + p |V| + q V^2) M g / 1000 * tanh(v_t / v_b),   V = 3.6 v_t [km/h]
    dx/dt = v_t

mu_i is the adhesion law of the surface under axle i during the period (exponential, eq 4, or
Polach's, which also depends on v_t; hhel_plant.adhesion / .polach), chosen by the scenario from
the time and from the axle's position x - offset_i on the track (AxleLayout). W_i = W, the
nominal axle load, unless LoadTransfer is on. r, J_m and the torque on the shaft are the nominal
ones unless the scenario gives true ones per axle (hhel_plant.traction_drive.TrueAxles: r_i, J_i,
and f_i T_m on the shaft); the torque is the command itself unless a TractionDrive (delay, slew,
lag) lies in between.

In a consist (hhel_plant.train) the locomotive does not integrate v_t itself: `couple` gives it
the train's state at t_k, v_t follows v_k + a_k (t - t_k) over the period, and the period-mean
tractive force sum_i mu_i W_i g it exerted (`mean_traction`) goes back to the train.

Interpretations of the paper (also in docs/model.md):
- T_L is taken at the motor shaft throughout (eq 1, T_L R_g = F_mu r); eq 3 writes it at the
  wheel. Consequently f_2 = -r T_L / (J_m R_g) - dv_t/dt (the paper's R_g^2 belongs to a wheel T_L).
- J_m = 11 kg m^2 is the whole rotating inertia of one drive referred to the motor shaft.
- l, p, q are the usual Davis coefficients in N/kN with V in km/h: taken literally in N and m/s
  the resistance at rest would be 0.5 M g = 29 MN. The factor tanh(v_t / v_b), with a small
  breakaway speed v_b, makes the resistance oppose motion without a discontinuity at rest
  (a train at rest with no traction stays at rest; it never pushes the train backwards).
- M = 6000 t is the whole train, locomotive included; W = 30 t is the load of each axle.
- Motor limits per axle: |T_m| <= min(T_peak, P / |omega_m|); a command beyond them is
  saturated and every saturation is reported in the StepReport.
- Driver's demand d (scenario `demand`, +1 full traction throughout unless it says otherwise):
  with d > 0 the limits above hold (T_m <= d min(T_peak, P / |omega_m|)); with d < 0 (electric
  brake) T_m >= -|d| T_brake(omega_m), the electric brake's envelope (ElectricBrake).
- Sanders (optional, hhel_plant.sanding): `step` takes the sander node's command of period k
  with the torques; a sanding bogie's axles see the scaled adhesion law over the period. Until
  then (the truth and measurements of t_k, published before the command) the sand of period
  k - 1 lies on the rail.

The stiff creep dynamics (dT_L/dv_s gives a pole near 1070 s^-1 on dry and 1390 s^-1 on wet
rail; 27 000 s^-1 on Polach's dry rail below its min_speed) are integrated with classic
fourth-order Runge-Kutta over `substeps` equal sub-steps per control period; tests/test_plant.py
and tests/test_polach.py bound the error against scipy's Radau at tight tolerance.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from hhel_core.drive import DriveParameters
from hhel_plant.adhesion import ContactLaws, Curve
from hhel_plant.sanding import Sanders, SandingSettings
from hhel_plant.traction_drive import DriveDynamics, TractionDrive, TrueAxles

KMH_PER_MS = 3.6


@dataclass(frozen=True)
class LocomotiveParameters:
    """Table 1 of the paper plus the motor limits and running resistance (SI unless noted).

    The values live in the scenario file (hhel_spec/scenarios/paper.yaml), the single source of truth.
    """

    total_mass: float
    """M [kg]: locomotive and train."""
    axle_load: float
    """W [kg]: mass carried by one driven axle."""
    motor_inertia: float
    """J_m [kg m^2]: rotating inertia of one drive, referred to the motor shaft."""
    wheel_radius: float
    """r [m]."""
    gear_ratio: float
    """R_g = omega_m / omega_d [-]."""
    axle_count: int
    """Number of driven axles (8: the HXD1F's two Bo-Bo units)."""
    peak_motor_torque: float
    """T_peak [N m] per motor: about 800 kN starting tractive effort for the locomotive."""
    axle_power: float
    """P [W] per motor: 9.6 MW for eight axles."""
    resistance_l: float
    """l [N/kN]."""
    resistance_p: float
    """p [N/kN per km/h]."""
    resistance_q: float
    """q [N/kN per (km/h)^2]."""
    resistance_breakaway_speed: float
    """v_b [m/s]: speed band over which the running resistance builds up from rest."""
    gravity: float
    """g [m/s^2]."""

    def __post_init__(self) -> None:
        for name in ("total_mass", "axle_load", "motor_inertia", "wheel_radius", "gear_ratio",
                     "peak_motor_torque", "axle_power", "resistance_breakaway_speed", "gravity"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be positive, got {getattr(self, name)}")
        for name in ("resistance_l", "resistance_p", "resistance_q"):
            if not getattr(self, name) >= 0:
                raise ValueError(f"{name} must be non-negative, got {getattr(self, name)}")
        if self.axle_count < 1:
            raise ValueError(f"axle_count must be at least 1, got {self.axle_count}")
        if self.axle_count * self.axle_load > self.total_mass:
            raise ValueError("total_mass must be at least axle_count * axle_load")

    @functools.cached_property
    def drive(self) -> DriveParameters:
        """One axle's drive with these values: what the observers and controllers are built with."""
        return DriveParameters(self.motor_inertia, self.wheel_radius, self.gear_ratio, self.axle_load, self.gravity,
                               self.peak_motor_torque, self.axle_power)

    @property
    def load_torque_per_adhesion(self) -> float:
        """T_L / mu = W g r / R_g [N m]: load torque at the motor shaft per unit adhesion."""
        return self.drive.load_torque_per_adhesion

    @property
    def creep_input_gain(self) -> float:
        """A_2 = r / (J_m R_g) [(m/s^2)/(N m)]: creep acceleration per motor torque."""
        return self.drive.creep_input_gain

    @property
    def speed_per_motor_speed(self) -> float:
        """r / R_g [m/rad]: wheel rim speed per motor speed."""
        return self.drive.speed_per_motor_speed

    def running_resistance(self, vehicle_speed: float) -> float:
        """F_d [N] at train speed v_t [m/s] (Davis form in N/kN and km/h), opposing motion."""
        speed_kmh = KMH_PER_MS * abs(vehicle_speed)
        specific = self.resistance_l + self.resistance_p * speed_kmh + self.resistance_q * speed_kmh**2
        return (specific * 1e-3 * self.total_mass * self.gravity
                * math.tanh(vehicle_speed / self.resistance_breakaway_speed))

    def torque_limit(self, motor_speed: np.ndarray) -> np.ndarray:
        """Largest |T_m| [N m] the motor can give at motor speed omega_m [rad/s]."""
        with np.errstate(divide="ignore"):
            power_limit = self.axle_power / np.abs(motor_speed)
        return np.minimum(self.peak_motor_torque, power_limit)


@dataclass(frozen=True)
class ElectricBrake:
    """The electric (regenerative) brake's force-speed envelope of the locomotive, shared equally by its axles.

    Rail force F_b(v) = min(F_max, P_max / v) * min(1, v / v_fade) at wheel rim speed v = omega_m r / R_g
    [m/s]: constant force, then constant power, fading linearly to zero below v_fade (a converter
    brakes on the motor's back-EMF: no electric braking torque at standstill, none that would turn
    the wheel backwards, v <= 0). Values and sources: hhel_spec/scenarios/braking.yaml and docs/model.md.
    """

    max_force: float
    """F_max [N]: the locomotive's maximum electric brake force at the rail."""
    max_power: float
    """P_max [W]: the locomotive's maximum electric brake power."""
    fade_speed: float
    """v_fade [m/s]: below it the brake force fades linearly to zero at standstill."""

    def __post_init__(self) -> None:
        for name in ("max_force", "max_power", "fade_speed"):
            if not (math.isfinite(getattr(self, name)) and getattr(self, name) > 0):
                raise ValueError(f"{name} must be positive and finite, got {getattr(self, name)}")

    def force(self, rim_speed: np.ndarray | float, axle_count: int) -> np.ndarray:
        """F_b / axle_count [N]: one axle's largest electric brake force at rim speed v [m/s]."""
        speed = np.maximum(rim_speed, 0.0)
        with np.errstate(divide="ignore", invalid="ignore"):
            envelope = np.minimum(self.max_force, self.max_power / speed)
        return envelope * np.minimum(1.0, speed / self.fade_speed) / axle_count


@dataclass(frozen=True)
class Measurement:
    """What the controllers may see at one control instant (sensor model applied)."""

    time: float
    """t_k [s]."""
    motor_speed: np.ndarray
    """omega_m [rad/s] per axle (encoder)."""
    applied_torque: np.ndarray
    """T_m [N m] per axle that was applied over [t_{k-1}, t_k] (converter feedback)."""
    vehicle_speed: float
    """v_t [m/s] (ground-speed radar)."""
    vehicle_acceleration: float
    """dv_t/dt [m/s^2] (accelerometer)."""
    demand: float = 1.0
    """d [-] over [t_k, t_{k+1}]: the driver's demand, +1 full traction, -1 full electric brake."""


@dataclass(frozen=True)
class Truth:
    """The plant's true per-axle contact state at one instant, for analysis only."""

    time: float
    adhesion: np.ndarray
    """mu [-]."""
    creep_speed: np.ndarray
    """v_s [m/s]."""
    load_torque: np.ndarray
    """T_L [N m] at the motor shaft."""
    surface: tuple[str, ...]
    """Rail surface name under each axle."""
    optimal_creep_speed: np.ndarray
    """v_opt [m/s] of the current surface at the current train speed."""
    max_adhesion: np.ndarray
    """mu_max [-] of the current surface at the current train speed."""
    axle_load: np.ndarray
    """W_i [kg]: the load each axle puts on the rail (W unless load transfer is on)."""


@dataclass(frozen=True)
class StepReport:
    """What happened to one control period's torque commands."""

    applied_torque: np.ndarray
    """T_m [N m] actually applied over the period, after the motor limits."""
    saturated: np.ndarray
    """True where the command exceeded the motor's limit and was clipped."""


@dataclass(frozen=True)
class SensorSettings:
    """Optional seeded measurement imperfections (all zero in the paper scenario)."""

    encoder_resolution: float = 0.0
    """Quantum of the motor-speed reading [rad/s]; 0 = exact."""
    motor_speed_noise: float = 0.0
    """Standard deviation of white noise on omega_m [rad/s]."""
    radar_noise: float = 0.0
    """Standard deviation of white noise on v_t [m/s]."""
    radar_bias: float = 0.0
    """Constant offset of the radar v_t reading [m/s]."""
    acceleration_noise: float = 0.0
    """Standard deviation of white noise on dv_t/dt [m/s^2]."""
    seed: int = 0
    """Seed of the noise generator: the same seed gives the same readings."""


class SensorModel:
    """The sensors of one run: SensorSettings plus the run's own random generator."""

    def __init__(self, settings: SensorSettings) -> None:
        self.settings = settings
        self._rng = np.random.default_rng(settings.seed)

    def read(self, motor_speed: np.ndarray, vehicle_speed: float, vehicle_acceleration: float):
        """Apply noise, bias and quantisation; returns (omega_m [rad/s], v_t [m/s], dv_t/dt [m/s^2])."""
        s = self.settings
        if s.motor_speed_noise > 0:
            motor_speed = motor_speed + s.motor_speed_noise * self._rng.standard_normal(motor_speed.shape)
        if s.encoder_resolution > 0:
            motor_speed = np.round(motor_speed / s.encoder_resolution) * s.encoder_resolution
        if s.radar_noise > 0:
            vehicle_speed = vehicle_speed + s.radar_noise * self._rng.standard_normal()
        if s.acceleration_noise > 0:
            vehicle_acceleration = vehicle_acceleration + s.acceleration_noise * self._rng.standard_normal()
        return motor_speed, float(vehicle_speed + s.radar_bias), float(vehicle_acceleration)


@dataclass(frozen=True)
class AxleLayout:
    """Where the axles are: Bo-Bo units of two two-axle bogies one behind the other, axle 1 leading.

    Axle i (0-based) is axle i % 2 of bogie (i // 2) % 2 of unit i // 4, and lies
    unit_length (i // 4) + bogie_centre_distance ((i // 2) % 2) + bogie_wheelbase (i % 2) [m]
    behind axle 1; even i lead their bogie. Defaults: the HXD1 (Wikipedia, "China Railways HXD1":
    length 35.222 m over both units, bogie centre distance 9 m, bogie wheelbase 2.8 m); the
    HXD1F is its 30 t axle-load derivative, taken with the same layout.
    """

    unit_length: float = 17.611
    """[m]: one Bo-Bo unit over its couplers (half the locomotive)."""
    bogie_centre_distance: float = 9.0
    """[m]: between the two bogie pivots of a unit."""
    bogie_wheelbase: float = 2.8
    """[m]: between the two axles of a bogie."""

    def __post_init__(self) -> None:
        if not 0 < self.bogie_wheelbase < self.bogie_centre_distance:
            raise ValueError(f"need 0 < bogie_wheelbase < bogie_centre_distance, got {self.bogie_wheelbase}, "
                             f"{self.bogie_centre_distance}")
        if not self.bogie_centre_distance + self.bogie_wheelbase < self.unit_length <= 1000.0:
            raise ValueError(f"need bogie_centre_distance + bogie_wheelbase < unit_length <= 1000 m, "
                             f"got {self.unit_length}")

    def offsets(self, axle_count: int) -> np.ndarray:
        """Distance [m] of each axle behind axle 1."""
        i = np.arange(axle_count)
        return (self.unit_length * (i // 4) + self.bogie_centre_distance * ((i // 2) % 2)
                + self.bogie_wheelbase * (i % 2))

    @staticmethod
    def leading(axle_count: int) -> np.ndarray:
        """True for the axles that lead their bogie (1, 3, 5, ... counted from 1)."""
        return np.arange(axle_count) % 2 == 0


@dataclass(frozen=True)
class LoadTransfer:
    """Quasi-static axle load transfer under traction (heights above rail level [m]).

    Tractive forces F_i [N] act forward at rail level. A bogie passes its force F_b = F_lead +
    F_trail to the car body through the traction rod at height h_t: the couple F_b h_t pitches
    it nose up, so its leading axle unloads and its trailing axle loads by F_b h_t / w_b
    (w_b bogie wheelbase). The unit's body takes F_u = sum of its two bogies at h_t and is held
    back by the coupler at h_c with F_u (quasi-static: the locomotive is 4 % of the train's mass,
    its own inertia is neglected); the couple F_u (h_c - h_t) unloads the leading bogie and loads
    the trailing one by F_u (h_c - h_t) / d_b (d_b bogie centre distance), half on each axle.
    Negative F (braking) reverses every sign. These are the two moment balances of the usual
    weight-transfer estimate for traction vehicles (see e.g. S. Iwnicki (ed.), Handbook of Railway
    Vehicle Dynamics, CRC 2006; no page is cited, the derivation is above). Suspension and pitch
    dynamics are left out. An axle that would be lifted off carries no load.
    Defaults: h_t = 0.5 m (a low traction rod, typical of modern Bo-Bo bogies; an assumption,
    not a published HXD1F figure), h_c = 0.88 m (coupler height of Chinese freight stock).
    """

    traction_rod_height: float = 0.5
    """h_t [m]."""
    coupler_height: float = 0.88
    """h_c [m]."""

    def __post_init__(self) -> None:
        for name in ("traction_rod_height", "coupler_height"):
            if not 0 < getattr(self, name) <= 5.0:
                raise ValueError(f"{name} must lie in (0, 5] m, got {getattr(self, name)}")

    def matrix(self, layout: AxleLayout, axle_count: int) -> np.ndarray:
        """T [-] with delta N = T @ F: normal load change per axle [N] from the tractive forces [N]."""
        transfer = np.zeros((axle_count, axle_count))
        pitch = self.traction_rod_height / layout.bogie_wheelbase
        body = (self.coupler_height - self.traction_rod_height) / layout.bogie_centre_distance / 2.0
        for first in range(0, axle_count - 1, 2):
            transfer[first, first:first + 2] -= pitch
            transfer[first + 1, first:first + 2] += pitch
        for first in range(0, axle_count - 3, 4):
            transfer[first:first + 2, first:first + 4] -= body
            transfer[first + 2:first + 4, first:first + 4] += body
        return transfer


class Locomotive:
    """The plant: `measure()` at t_k, then `step(torque_command)` integrates to t_{k+1}.

    `surfaces_at(k, positions)` must return the adhesion law under each axle during period k,
    given each axle's position on the track at t_k (distance x - offset_i [m]); the rail surface
    is constant within a control period and may change at its boundaries. With `load_transfer`,
    the axle loads W_i [kg] of period k follow from the tractive forces mu_i W_i g at t_k (the
    loads of period k - 1), also held over the period: a one-period lag. With `true_axles` the
    plant runs with those r_i, J_i, f_i (the measurements stay what the sensors see: omega_m and
    the converter's own torque); with `drive` the commands pass through TractionDrive.
    """

    def __init__(
        self,
        parameters: LocomotiveParameters,
        control_period: float,
        surfaces_at,
        substeps: int = 4,
        initial_vehicle_speed: float = 0.0,
        sensors: SensorSettings = SensorSettings(),
        layout: AxleLayout = AxleLayout(),
        load_transfer: LoadTransfer | None = None,
        lead_offset: float = 0.0,
        demand_at=None,
        electric_brake: ElectricBrake | None = None,
        sanding: SandingSettings | None = None,
        true_axles: TrueAxles | None = None,
        drive: DriveDynamics | None = None,
    ) -> None:
        if not control_period > 0 or substeps < 1:
            raise ValueError(f"need control_period > 0 and substeps >= 1, got {control_period}, {substeps}")
        self.parameters = parameters
        self.control_period = control_period
        self.substeps = substeps
        self.surfaces_at = surfaces_at
        self.demand_at = demand_at
        """step k -> the driver's demand d [-] of period k (None: +1, full traction throughout)."""
        self.electric_brake = electric_brake
        self.sanders = None if sanding is None else Sanders(sanding, parameters.axle_count, control_period)
        """The bogies' sanders (hhel_plant.sanding), None without them."""
        self.sensors = SensorModel(sensors)
        self.step_index = 0
        axles = true_axles or TrueAxles.nominal(parameters.axle_count, parameters.wheel_radius,
                                                parameters.motor_inertia)
        speed_ratio = self._speed_ratio = axles.speed_per_motor_speed(parameters.gear_ratio)
        self._load_torque_per_adhesion = axles.load_torque_per_adhesion(parameters.axle_load, parameters.gravity,
                                                                        parameters.gear_ratio)
        self._motor_inertia = np.array(axles.motor_inertia)
        self._torque_factor = np.array(axles.torque_factor)
        self.drive = None if drive is None else TractionDrive(drive, parameters.axle_count, control_period)
        self.motor_speed = initial_vehicle_speed / speed_ratio
        self.vehicle_speed = float(initial_vehicle_speed)
        self.distance = 0.0
        self.applied_torque = np.zeros(parameters.axle_count)
        self.axle_offsets = lead_offset + layout.offsets(parameters.axle_count)
        """[m] of each axle behind the head of the train (axle 1, unless in a consist)."""
        self.train_acceleration: float | None = None
        """a_k [m/s^2] of the train over the current period, when in a consist (`couple`)."""
        self.mean_traction = 0.0
        """[N] period-mean tractive force sum_i mu_i W_i g of the last period (RK4 quadrature)."""
        self.axle_load = np.full(parameters.axle_count, parameters.axle_load)
        """W_i [kg] over the current period."""
        self._transfer = None if load_transfer is None else load_transfer.matrix(layout, parameters.axle_count)
        self._load_torque = self.axle_load * parameters.gravity * speed_ratio
        self._surface_curves: tuple[Curve, ...] = ()
        """The curves under the axles over the current period, before sand."""
        self._curves: ContactLaws | None = None
        self._curves = self._curve_arrays(self.step_index)

    @property
    def time(self) -> float:
        """t_k [s] of the current control instant."""
        return self.step_index * self.control_period

    @property
    def demand(self) -> float:
        """d [-] of the current period: +1 full traction, -1 full electric brake."""
        return 1.0 if self.demand_at is None else self.demand_at(self.step_index)

    @property
    def axle_positions(self) -> np.ndarray:
        """Position [m] of each axle on the track: x - offset_i (the head of the train starts at 0)."""
        return self.distance - self.axle_offsets

    def _curve_arrays(self, step_index: int) -> ContactLaws:
        curves: tuple[Curve, ...] = tuple(self.surfaces_at(step_index, self.axle_positions))
        if len(curves) != self.parameters.axle_count:
            raise ValueError(f"surface schedule gives {len(curves)} surfaces for {self.parameters.axle_count} axles")
        self._surface_curves = curves
        return self._sanded_laws()

    def _sanded_laws(self) -> ContactLaws:
        """The contact laws of the current period: its surfaces with the sand on them (a law
        object reused while the curves are the same objects)."""
        curves = self._surface_curves
        if self.sanders is not None:
            curves = tuple(self.sanders.apply(list(curves), self.vehicle_speed))
        previous = self._curves
        if previous is not None and all(c is d for c, d in zip(curves, previous.curves)):
            return previous
        return ContactLaws(curves)

    def _contact(self, motor_speed: np.ndarray, vehicle_speed: float):
        """(creep speed [m/s], mu [-]) per axle for the current surfaces (odd in v_s)."""
        creep = motor_speed * self._speed_ratio - vehicle_speed
        return creep, self._curves.adhesion(creep, vehicle_speed)

    def derivatives(self, motor_speed: np.ndarray, vehicle_speed: float, torque: np.ndarray):
        """Right-hand side: (d omega_m/dt [rad/s^2], dv_t/dt [m/s^2], dx/dt [m/s])."""
        return self._rates(motor_speed, vehicle_speed, torque * self._torque_factor)[:3]

    def _rates(self, motor_speed: np.ndarray, vehicle_speed: float, shaft_torque: np.ndarray):
        """derivatives() at the torque on the shafts f_i T_m [N m], and the tractive force
        sum_i mu_i W_i g [N]; dv_t/dt is the train's a_k in a consist."""
        p = self.parameters
        mu = self._curves.adhesion(motor_speed * self._speed_ratio - vehicle_speed, vehicle_speed)
        if self._transfer is None:
            motor_acceleration = (shaft_torque - mu * self._load_torque_per_adhesion) / self._motor_inertia
            traction = float(np.add.reduce(mu)) * p.axle_load * p.gravity
        else:
            motor_acceleration = (shaft_torque - mu * self._load_torque) / self._motor_inertia
            traction = math.fsum(mu * self.axle_load) * p.gravity  # not BLAS's dot: see _transfer_load
        if self.train_acceleration is None:
            vehicle_acceleration = (traction - p.running_resistance(vehicle_speed)) / p.total_mass
        else:
            vehicle_acceleration = self.train_acceleration
        return motor_acceleration, vehicle_acceleration, vehicle_speed, traction

    def couple(self, vehicle_speed: float, distance: float, acceleration: float) -> None:
        """In a consist, at t_k: the train's speed v_k [m/s], head position x_k [m] and the
        acceleration a_k [m/s^2] it holds over period k (hhel_plant.train). Sets the period's
        surfaces (and axle loads) from the axles' positions on the train's track."""
        self.vehicle_speed, self.distance = float(vehicle_speed), float(distance)
        self.train_acceleration = float(acceleration)
        self._next_period()

    def measure(self) -> Measurement:
        """Sensor readings at t_k."""
        _, acceleration, _ = self.derivatives(self.motor_speed, self.vehicle_speed, self.applied_torque)
        motor_speed, vehicle_speed, acceleration = self.sensors.read(self.motor_speed, self.vehicle_speed, acceleration)
        return Measurement(
            time=self.time,
            motor_speed=motor_speed,
            applied_torque=self.applied_torque.copy(),
            vehicle_speed=vehicle_speed,
            vehicle_acceleration=acceleration,
            demand=self.demand,
        )

    def truth(self) -> Truth:
        """True contact state at t_k (surfaces and axle loads of period k)."""
        laws = self._curves
        creep, mu = self._contact(self.motor_speed, self.vehicle_speed)
        load_torque = mu * (self._load_torque_per_adhesion if self._transfer is None else self._load_torque)
        optimal_creep_speed, max_adhesion = laws.optimum(self.vehicle_speed)
        return Truth(
            time=self.time,
            adhesion=mu,
            creep_speed=creep,
            load_torque=load_torque,
            surface=tuple(c.name for c in laws.curves),
            optimal_creep_speed=optimal_creep_speed,
            max_adhesion=max_adhesion,
            axle_load=self.axle_load.copy(),
        )

    def checked_command(self, torque_command: np.ndarray) -> np.ndarray:
        """Commands [N m] as a float array; ValueError for a wrong shape or a non-finite one."""
        torque_command = np.asarray(torque_command, dtype=float)
        if torque_command.shape != (self.parameters.axle_count,):
            raise ValueError(f"torque command must have {self.parameters.axle_count} entries, "
                             f"got {torque_command.shape}")
        bad = np.flatnonzero(~np.isfinite(torque_command))
        if bad.size:
            raise ValueError(f"non-finite torque command on axle {int(bad[0]) + 1}: {torque_command[bad[0]]}")
        return torque_command

    def limit_torque(self, torque_command: np.ndarray) -> StepReport:
        """Saturate commands [N m] to the motor limits at the current speed; reject non-finite ones."""
        torque_command = self.checked_command(torque_command)
        limit = self.parameters.torque_limit(self.motor_speed)
        demand = self.demand
        if demand > 0:
            applied = np.clip(torque_command, -limit, limit if demand == 1.0 else demand * limit)
        else:
            applied = np.clip(torque_command, demand * self.brake_torque_limit(), limit)
        return StepReport(applied_torque=applied, saturated=applied != torque_command)

    def brake_torque_limit(self) -> np.ndarray:
        """Largest electric brake |T_m| [N m] per axle at the current motor speeds (0 without a brake)."""
        p = self.parameters
        if self.electric_brake is None:
            return np.zeros(p.axle_count)
        rim_speed = self.motor_speed * self._speed_ratio  # each wheel's true radius (true_axles)
        return self.electric_brake.force(rim_speed, p.axle_count) * self._speed_ratio

    def step(self, torque_command: np.ndarray, sand_command: np.ndarray | None = None) -> StepReport:
        """Apply torque commands [N m] over one control period and advance to t_{k+1}; through the
        TractionDrive if there is one (the report's torque is then the period mean of its lag).
        With sanders, `sand_command` (bool per bogie; None: no sand) opens their valves over the
        period (hhel_plant.sanding)."""
        if self.sanders is not None:
            bogies = len(self.sanders.sanding)
            self.sanders.open(np.zeros(bogies, dtype=bool) if sand_command is None else sand_command)
            self._curves = self._sanded_laws()
        elif sand_command is not None:
            raise ValueError("a sand command for a locomotive without sanders")
        if self.drive is None:
            report = self.limit_torque(torque_command)
        else:
            limited = self.limit_torque(self.drive.delayed(self.checked_command(torque_command)))
            report = StepReport(applied_torque=self.drive.respond(limited.applied_torque), saturated=limited.saturated)
        torque = report.applied_torque
        h = self.control_period / self.substeps
        half, sixth = 0.5 * h, h / 6.0
        shaft_torque = torque * self._torque_factor
        omega, v, x = self.motor_speed, self.vehicle_speed, self.distance
        impulse = 0.0
        f = self._rates
        for _ in range(self.substeps):
            k1w, k1v, k1x, f1 = f(omega, v, shaft_torque)
            k2w, k2v, k2x, f2 = f(omega + half * k1w, v + half * k1v, shaft_torque)
            k3w, k3v, k3x, f3 = f(omega + half * k2w, v + half * k2v, shaft_torque)
            k4w, k4v, k4x, f4 = f(omega + h * k3w, v + h * k3v, shaft_torque)
            omega = omega + sixth * (k1w + 2.0 * k2w + 2.0 * k3w + k4w)
            v = v + sixth * (k1v + 2.0 * k2v + 2.0 * k3v + k4v)
            x = x + sixth * (k1x + 2.0 * k2x + 2.0 * k3x + k4x)
            impulse += sixth * (f1 + 2.0 * f2 + 2.0 * f3 + f4)
        self.motor_speed, self.vehicle_speed, self.distance = omega, v, x
        self.mean_traction = impulse / self.control_period
        self.applied_torque = torque
        self.step_index += 1
        if self.train_acceleration is None:  # in a consist, `couple` does it with the train's state
            self._next_period()
        return report

    def _next_period(self) -> None:
        """Surfaces (and axle loads) of the period starting at the current t_k."""
        self._curves = self._curve_arrays(self.step_index)
        if self._transfer is not None:
            self._transfer_load()

    def _transfer_load(self) -> None:
        """Axle loads of the coming period from the tractive forces mu_i W_i g [N] at t_k. Each
        axle's transferred force is summed with math.fsum (correctly rounded), not by a matrix
        product: BLAS kernels, picked for the CPU, sum in their own order, and the run's results
        differed in the last bits between an Intel and an AMD machine."""
        p = self.parameters
        _, mu = self._contact(self.motor_speed, self.vehicle_speed)
        force = mu * self.axle_load * p.gravity
        transferred = np.array([math.fsum(row) for row in self._transfer * force])
        self.axle_load = np.maximum(p.axle_load + transferred / p.gravity, 0.0)
        self._load_torque = self.axle_load * p.gravity * self._speed_ratio
