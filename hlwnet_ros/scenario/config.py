"""The scenario: every physical and modelling choice of an HLWNet run, in one dataclass.

A :class:`Scenario` fixes the room, the access points, the channel models, the traffic
model and the load-balancing constants. It does not fix the run (number of UEs, speed,
policy, seed): those live in :class:`hlwnet_ros.engine.run_config.RunConfig`.

Every field carries its docstring below it (CleanRL style) and its allowed range or
choices in ``metadata``; :func:`field_docs` reads the docstrings back from the source so
``hlwnet scenario show`` can print them. Where the paper and the authors' code disagree
(MODEL.md §9) the choice is a field, never a buried constant.
"""

import ast
import dataclasses
import functools
import hashlib
import inspect
import json
import math
from dataclasses import dataclass, field
from typing import Any

from hlwnet_ros.errors import ConfigError


def _rng(lo, hi, lo_open=False, hi_open=False):
    return {'range': (lo, hi, lo_open, hi_open)}


def _choice(*options):
    return {'choices': tuple(options)}


#: Fields that change the channel (the SINR map cache key and the model-compatibility
#: hash depend on exactly these).
PHYSICS_FIELDS = (
    'room_length_m', 'room_width_m', 'room_height_m', 'lifi_grid', 'lifi_spacing_m',
    'lifi_height_m', 'wifi_x_m', 'wifi_y_m', 'wifi_height_m', 'ue_height_m',
    'lifi_tx_power_w', 'lifi_modulation_ka', 'pd_responsivity_a_per_w', 'lifi_noise_psd_w_hz',
    'lifi_bandwidth_hz', 'led_semi_angle_deg', 'pd_fov_deg', 'pd_area_m2',
    'concentrator_index', 'optical_filter_gain', 'wall_reflectivity', 'wall_mesh_m',
    'lifi_nlos', 'los_cutoff', 'nlos_cosines', 'lifi_interference', 'wifi_tx_power_dbm',
    'wifi_noise_psd_dbm_hz', 'wifi_bandwidth_hz', 'wifi_carrier_hz', 'wifi_breakpoint_m',
    'wifi_wall_loss_db', 'wifi_shadowing_near_db', 'wifi_shadowing_far_db', 'wifi_fading',
    'wifi_fading_seed', 'sinr_min_db', 'sinr_max_db', 'lifi_capacity', 'wifi_capacity',
    'channel_resolution_m',
)


@dataclass(frozen=True)
class Scenario:
    """Physical set-up and modelling choices of an HLWNet (MODEL.md §1-§5, §7, §10)."""

    name: str = 'ji2024'
    """Preset name this scenario was derived from (informational)."""

    # --- room and access points (MODEL.md §1) ---------------------------------------
    room_length_m: float = field(default=10.0, metadata=_rng(1.0, 100.0))
    """Room extent along x, metres."""
    room_width_m: float = field(default=10.0, metadata=_rng(1.0, 100.0))
    """Room extent along y, metres."""
    room_height_m: float = field(default=3.0, metadata=_rng(1.0, 20.0))
    """Room height (floor to ceiling), metres."""
    lifi_grid: int = field(default=4, metadata=_rng(1, 10))
    """LiFi APs per side of the square ceiling grid (4 gives the paper's 16 APs)."""
    lifi_spacing_m: float = field(default=2.5, metadata=_rng(0.1, 50.0))
    """Distance between neighbouring LiFi APs, metres; the grid is centred in the room."""
    lifi_height_m: float = field(default=3.0, metadata=_rng(0.5, 20.0))
    """Height of the LiFi APs (ceiling), metres."""
    wifi_x_m: float = field(default=5.0, metadata=_rng(0.0, 100.0))
    """WiFi AP x position, metres."""
    wifi_y_m: float = field(default=5.0, metadata=_rng(0.0, 100.0))
    """WiFi AP y position, metres."""
    wifi_height_m: float = field(default=0.5, metadata=_rng(0.0, 20.0))
    """WiFi AP height, metres."""
    ue_height_m: float = field(default=0.0, metadata=_rng(0.0, 2.0))
    """Height of every UE's photodiode (facing up), metres; the authors' UEs sit on the floor."""

    # --- LiFi channel (MODEL.md §2.1) ---------------------------------------------
    lifi_tx_power_w: float = field(default=3.0, metadata=_rng(0.0, 100.0, lo_open=True))
    """Optical transmit power P_mod of each LiFi AP, watts."""
    lifi_modulation_ka: float = field(default=0.8, metadata=_rng(0.0, 1.0, lo_open=True))
    """Modulation factor K_a; the effective optical power is P_mod * K_a (2.4 W)."""
    pd_responsivity_a_per_w: float = field(default=0.53, metadata=_rng(0.0, 10.0, lo_open=True))
    """Photodiode responsivity R_pd, A/W."""
    lifi_noise_psd_w_hz: float = field(default=1e-21, metadata=_rng(0.0, 1e-10, lo_open=True))
    """LiFi receiver noise power spectral density N_LiFi, W/Hz (A^2/Hz)."""
    lifi_bandwidth_hz: float = field(default=20e6, metadata=_rng(0.0, 1e10, lo_open=True))
    """LiFi baseband bandwidth B_LiFi, Hz."""
    led_semi_angle_deg: float = field(default=60.0, metadata=_rng(0.0, 90.0, True, True))
    """LED half-power semi-angle Phi_1/2, degrees (Lambertian order m = -1/log2(cos Phi))."""
    pd_fov_deg: float = field(default=80.0, metadata=_rng(0.0, 90.0, True, True))
    """Photodiode field of view (half angle), degrees."""
    pd_area_m2: float = field(default=1e-4, metadata=_rng(0.0, 1.0, lo_open=True))
    """Photodiode physical area A, square metres."""
    concentrator_index: float = field(default=1.5, metadata=_rng(1.0, 5.0))
    """Refractive index n of the optical concentrator; gain n^2 / sin^2(FOV)."""
    optical_filter_gain: float = field(default=1.0, metadata=_rng(0.0, 1.0, lo_open=True))
    """Optical filter gain T_s; the authors' code has none (= 1)."""
    wall_reflectivity: float = field(default=0.8, metadata=_rng(0.0, 1.0))
    """Reflectivity of the four walls for first-order NLoS paths."""
    wall_mesh_m: float = field(default=0.1, metadata=_rng(0.01, 1.0))
    """Side of the square wall cells the NLoS integral is meshed into, metres."""
    lifi_nlos: bool = True
    """Include first-order reflections from the four walls (floor and ceiling are not)."""
    los_cutoff: str = field(default='fov', metadata=_choice('fov', 'semi-angle'))
    """Angle beyond which the LoS gain is zero: the receiver FOV (what the authors' saved
    SINR table shows, MODEL.md §2.3) or the LED semi-angle (what their functions do, §9.12)."""
    nlos_cosines: str = field(default='wall-normal',
                              metadata=_choice('wall-normal', 'x-difference'))
    """How the NLoS wall cosines are computed: along each wall's normal (the physics; our fix)
    or from the x-difference on all four walls (the authors' code quirk, MODEL.md §2.1)."""
    lifi_interference: str = field(default='four-colour',
                                   metadata=_choice('four-colour', 'full', 'none'))
    """Co-channel LiFi interference: 4-colour reuse with 3 interferers per AP (the authors'
    code), every other LiFi AP (the paper's equation), or none."""

    # --- WiFi channel (MODEL.md §2.2) ---------------------------------------------
    wifi_tx_power_dbm: float = field(default=20.0, metadata=_rng(-30.0, 40.0))
    """WiFi transmit power P_WiFi, dBm."""
    wifi_noise_psd_dbm_hz: float = field(default=-174.0, metadata=_rng(-220.0, -100.0))
    """WiFi noise power spectral density N_WiFi, dBm/Hz."""
    wifi_bandwidth_hz: float = field(default=20e6, metadata=_rng(0.0, 1e10, lo_open=True))
    """WiFi bandwidth B_WiFi, Hz."""
    wifi_carrier_hz: float = field(default=2.4e9, metadata=_rng(1e8, 1e11))
    """WiFi carrier frequency f, Hz."""
    wifi_breakpoint_m: float = field(default=3.0, metadata=_rng(0.1, 100.0))
    """Breakpoint distance d_BP of the WiFi path-loss model, metres."""
    wifi_wall_loss_db: float = field(default=20.0, metadata=_rng(0.0, 100.0))
    """Constant wall attenuation added to the free-space loss, dB."""
    wifi_shadowing_near_db: float = field(default=3.0, metadata=_rng(0.0, 50.0))
    """Constant shadowing X for d <= d_BP, dB (not random, as in the authors' code)."""
    wifi_shadowing_far_db: float = field(default=5.0, metadata=_rng(0.0, 50.0))
    """Constant shadowing X for d > d_BP, dB."""
    wifi_fading: str = field(default='uniform', metadata=_choice('uniform', 'rayleigh', 'none'))
    """Small-scale fading of the NLoS part: uniform(0,1) real/imaginary parts (the authors'
    Python code and their saved table), Rayleigh (their MATLAB), or none (mean power)."""
    wifi_fading_seed: int = field(default=2024, metadata=_rng(0, 2**32 - 1))
    """Seed of the WiFi fading draw; one draw per map cell, frozen for the scenario."""

    # --- SINR, capacity, allocation (MODEL.md §3) ---------------------------------
    sinr_min_db: float = field(default=-20.0, metadata=_rng(-100.0, 100.0))
    """Lower clip of every SINR, dB (applied at lookup, as the authors did)."""
    sinr_max_db: float = field(default=70.0, metadata=_rng(-100.0, 200.0))
    """Upper clip of every SINR, dB."""
    lifi_capacity: str = field(default='shannon', metadata=_choice('shannon', 'paper'))
    """LiFi capacity formula: B*log2(1+SINR) (the authors' code) or
    (B/2)*log2(1 + e/(2*pi)*SINR) (the paper's equation, MODEL.md §9.1)."""
    wifi_capacity: str = field(default='shannon', metadata=_choice('shannon',))
    """WiFi capacity formula: B*log2(1+SINR) (paper and code agree)."""
    allocation: str = field(default='equal', metadata=_choice('equal', 'pf'))
    """TDMA time share within an AP: equal 1/N_i (every MS-ATCNN script) or per-AP
    proportional fairness on the capped rates (the paper's wording, MODEL.md §9.2)."""
    channel_mode: str = field(default='map', metadata=_choice('map', 'exact'))
    """How the engine evaluates the channel: a precomputed SINR map with nearest-cell lookup
    (the authors' method) or the exact model at each UE position."""
    channel_resolution_m: float = field(default=0.1, metadata=_rng(0.01, 1.0))
    """Cell size of the SINR map, metres (cell centres at 0.05, 0.15, ... for 0.1)."""

    # --- time, traffic (MODEL.md §4, §5) ------------------------------------------
    step_s: float = field(default=0.01, metadata=_rng(0.001, 0.1))
    """Simulation time step, seconds (code 10 ms; the paper's Alg. 1 says 1 ms, §9.4)."""
    rate_mean_mbps: float = field(default=100.0, metadata=_rng(0.0, 1e4, lo_open=True))
    """Mean of the Gamma data-rate requirement R_j before clipping, Mbps."""
    rate_shape: float = field(default=1.0, metadata=_rng(0.0, 100.0, lo_open=True))
    """Shape k of the Gamma data-rate requirement."""
    rate_min_mbps: float = field(default=10.0, metadata=_rng(0.0, 1e4, lo_open=True))
    """Lower clip of R_j, Mbps."""
    rate_max_mbps: float = field(default=500.0, metadata=_rng(0.0, 1e5, lo_open=True))
    """Upper clip of R_j, Mbps."""

    # --- mobility (MODEL.md §5) ---------------------------------------------------
    rwp_speed: str = field(default='constant', metadata=_choice('constant', 'per-leg'))
    """Random waypoint speeds: each UE keeps its drawn speed on every leg (the evaluation), or
    draws a new speed uniformly on [speed_min, speed_max] at every waypoint (label collection)."""
    gauss_markov_alpha: float = field(default=0.8, metadata=_rng(0.0, 1.0))
    """Gauss-Markov memory alpha (the paper's 'direction randomness')."""
    gauss_markov_speed_std_mps: float = field(default=1.0, metadata=_rng(0.0, 20.0))
    """Gauss-Markov speed standard deviation sigma, m/s."""
    gauss_markov_heading_std_rad: float = field(default=0.01, metadata=_rng(0.0, 10.0))
    """Gauss-Markov heading noise sigma per step, radians (pymobility reuses the per-step
    speed sigma of 0.01 here, so the authors' heading noise is tiny)."""
    random_walk_flight_m: float = field(default=20.0, metadata=_rng(0.01, 1000.0))
    """Random-walk flight length before a new direction is drawn, metres."""
    random_walk_direction: str = field(default='uniform',
                                       metadata=_choice('uniform', 'pymobility'))
    """Direction law of a new random-walk flight: a uniform angle, or pymobility's
    normalise(U(0,1) - 0.5 per axis) that the authors' code used (biased to the diagonals)."""

    # --- load balancing (MODEL.md §7) ---------------------------------------------
    gt_candidates: int = field(default=5, metadata=_rng(1, 17))
    """N_f: how many best-SINR APs a mutating UE tries in game theory (authors' sims: 5)."""
    gt_target_satisfaction: float = field(default=0.99, metadata=_rng(0.0, 1.0))
    """Game theory stops once the mean satisfaction reaches this value."""
    gt_max_rounds: int = field(default=1000, metadata=_rng(1, 10**7))
    """Guard against the authors' infinite loop (all mutation probabilities zero): at most
    this many passes over the UEs."""
    sss_ttt_s: float = field(default=0.16, metadata=_rng(0.0, 10.0))
    """Time-to-trigger of the standard (3GPP) handover for SSS, seconds."""
    sss_hysteresis_db: float = field(default=1.0, metadata=_rng(0.0, 30.0))
    """Handover margin of the standard handover, dB."""
    handover_interruption: bool = False
    """Zero throughput during a handover (beyond the paper; off in ji2024)."""
    hho_interruption_s: float = field(default=0.2, metadata=_rng(0.0, 10.0))
    """Interruption of a horizontal (LiFi-LiFi) handover, seconds."""
    vho_interruption_s: float = field(default=0.5, metadata=_rng(0.0, 10.0))
    """Interruption of a vertical (LiFi-WiFi) handover, seconds."""

    def __post_init__(self):
        """Validate every field; raises :class:`ConfigError` naming the field."""
        for f in dataclasses.fields(self):
            _check_field(f, getattr(self, f.name))
        if self.sinr_min_db >= self.sinr_max_db:
            raise ConfigError(f'sinr_min_db ({self.sinr_min_db}) must be below sinr_max_db '
                              f'({self.sinr_max_db})')
        if self.rate_min_mbps > self.rate_max_mbps:
            raise ConfigError(f'rate_min_mbps ({self.rate_min_mbps}) must not exceed '
                              f'rate_max_mbps ({self.rate_max_mbps})')
        self._check_inside_the_room()
        span = (self.lifi_grid - 1) * self.lifi_spacing_m
        if span > min(self.room_length_m, self.room_width_m):
            raise ConfigError(f'lifi_grid x lifi_spacing_m spans {span:g} m, more than the room '
                              f'(room_length_m {self.room_length_m:g} m x room_width_m '
                              f'{self.room_width_m:g} m)')

    def _check_inside_the_room(self):
        """The WiFi AP, the LiFi ceiling and the UEs' plane lie in the room (walls included)."""
        for name, value, bound in (('wifi_x_m', self.wifi_x_m, 'room_length_m'),
                                   ('wifi_y_m', self.wifi_y_m, 'room_width_m'),
                                   ('wifi_height_m', self.wifi_height_m, 'room_height_m'),
                                   ('lifi_height_m', self.lifi_height_m, 'room_height_m'),
                                   ('ue_height_m', self.ue_height_m, 'room_height_m')):
            if value > getattr(self, bound):
                raise ConfigError(f'{name} = {value:g} m puts it outside the room ({bound} '
                                  f'{getattr(self, bound):g} m)')
        if self.ue_height_m >= self.lifi_height_m:
            raise ConfigError(f'ue_height_m ({self.ue_height_m:g} m) must be below '
                              f'lifi_height_m ({self.lifi_height_m:g} m): the LiFi APs '
                              'shine down onto the UEs')

    # --- derived quantities ---------------------------------------------------------
    @property
    def n_lifi(self) -> int:
        """Number of LiFi APs (paper indices 0 .. n_lifi-1)."""
        return self.lifi_grid ** 2

    @property
    def n_aps(self) -> int:
        """Number of APs: the LiFi APs plus the single WiFi AP (last index)."""
        return self.n_lifi + 1

    @property
    def wifi_index(self) -> int:
        """0-based index of the WiFi AP (paper's AP 17 for 16 LiFi APs)."""
        return self.n_lifi

    def replace(self, **changes) -> 'Scenario':
        """Return a copy with ``changes`` applied (validated)."""
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict:
        """Plain-dict form (JSON/YAML safe)."""
        return dataclasses.asdict(self)

    def physics_hash(self) -> str:
        """Short hash of the fields that determine the channel (map cache and model key)."""
        payload = json.dumps({k: getattr(self, k) for k in PHYSICS_FIELDS}, sort_keys=True)
        return hashlib.sha256(payload.encode()).hexdigest()[:16]


def _check_field(f: dataclasses.Field, value: Any) -> None:
    name = f.name
    if f.type in (float, 'float'):
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f'{name} must be a number, got {value!r}')
        if not math.isfinite(value):
            raise ConfigError(f'{name} must be finite, got {value!r}')
    elif f.type in (int, 'int'):
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f'{name} must be an integer, got {value!r}')
    elif f.type in (bool, 'bool'):
        if not isinstance(value, bool):
            raise ConfigError(f'{name} must be true or false, got {value!r}')
    elif f.type in (str, 'str'):
        if not isinstance(value, str):
            raise ConfigError(f'{name} must be a string, got {value!r}')
    if 'choices' in f.metadata and value not in f.metadata['choices']:
        allowed = ', '.join(f.metadata['choices'])
        raise ConfigError(f'{name} must be one of {allowed}; got {value!r}')
    if 'range' in f.metadata:
        lo, hi, lo_open, hi_open = f.metadata['range']
        bad_lo = value <= lo if lo_open else value < lo
        bad_hi = value >= hi if hi_open else value > hi
        if bad_lo or bad_hi:
            raise ConfigError(f'{name} = {value!r} is out of range '
                              f'{"(" if lo_open else "["}{lo}, {hi}{")" if hi_open else "]"}')


def allowed_values(name: str) -> str:
    """Human-readable allowed range or choices of a field, e.g. ``'[1.0, 100.0]'``."""
    f = {f.name: f for f in dataclasses.fields(Scenario)}[name]
    if 'choices' in f.metadata:
        return ' | '.join(f.metadata['choices'])
    if 'range' in f.metadata:
        lo, hi, lo_open, hi_open = f.metadata['range']
        return f'{"(" if lo_open else "["}{lo}, {hi}{")" if hi_open else "]"}'
    return 'true | false' if f.type in (bool, 'bool') else 'any'


@functools.lru_cache(maxsize=None)
def field_docs() -> dict:
    """Map each field name to the docstring literal written below it in the source."""
    tree = ast.parse(inspect.getsource(Scenario))
    body = tree.body[0].body
    docs = {}
    for stmt, nxt in zip(body, body[1:]):
        if (isinstance(stmt, ast.AnnAssign) and isinstance(nxt, ast.Expr)
                and isinstance(nxt.value, ast.Constant) and isinstance(nxt.value.value, str)):
            docs[stmt.target.id] = ' '.join(nxt.value.value.split())
    return docs
