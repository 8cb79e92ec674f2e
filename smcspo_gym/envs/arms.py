"""The built-in arms: the paper's PUMA 560 and SCARA, and the Franka Emika Panda (lazily).

PUMA 560 drive data are the Corke & Armstrong-Helouvry values as catalogued on the motor side by
roboticstoolbox-python (``Puma560.py``); ``tests/sim/test_puma_model.py`` checks them against the
toolbox. They are converted to the link side by :class:`~smcspo_gym.envs.spec.RobotSpec`, once:

- reflected rotor inertia ``Jm * G**2``;
- viscous friction ``B * G**2``;
- Coulomb friction ``|G| * Tc``, ordered ``(for qd > 0, for qd < 0)``.

The Panda is an arm from a URDF like any user's (``RobotSpec.from_urdf``), built on first use
(:func:`panda`), so that importing the package parses no URDF. :data:`ROBOTS` maps each name to
its spec.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator, Mapping
from typing import Any

from smcspo_gym.envs import nominal, trajectories
from smcspo_gym.envs.spec import RobotSpec
from smcspo_gym.envs.spec_factories import Camera


def _puma_nominal_models(spec: RobotSpec) -> dict[str, Any]:
    """Section 9's slender-rod model, and the same plus the catalogued reflected rotor inertia."""
    paper = nominal.PumaSlenderRod()
    return {
        "paper": paper,
        "paper+motor": nominal.AddedInertia(paper, tuple(spec.reflected_inertia.tolist())),
    }


def _scara_nominal_models(spec: RobotSpec) -> dict[str, Any]:
    """Section 8's model, eq. (51): the plant itself."""
    return {"paper": nominal.ScaraInertia()}


PUMA560 = RobotSpec(
    name="PUMA560",
    urdf="puma560.urdf",
    joint_names=("joint1", "joint2", "joint3"),
    payload_link="payload",
    # Link 1 (0, 0.35, 0) and link 3 (0.066, 0.086, 0.0125) violate the triangle inequality.
    restore_inertia={0: (0.0, 0.35, 0.0), 2: (0.066, 0.086, 0.0125)},
    gear_ratio=(-62.6111, 107.815, -53.7063),
    rotor_inertia=(200e-6, 200e-6, 200e-6),
    viscous_motor=(1.48e-3, 0.817e-3, 1.38e-3),
    coulomb_motor=((0.395, -0.435), (0.126, -0.071), (0.132, -0.105)),
    torque_limit=(100.0, 200.0, 100.0),
    velocity_limit=20.0,
    control_hz=600.0,
    physics_hz=6000.0,
    encoder_counts=5000,
    coulomb_default=True,
    gravity_default=True,
    reference=trajectories.paper_puma,
    nominal_models=_puma_nominal_models,
    camera=Camera(target=(0.2, 0.0, 0.6), distance=2.0, yaw=50.0, pitch=-20.0),
    # Comparable to the Corke Coulomb levels (24.7, 13.6, 7.1 N*m), the error the residual learns.
    residual_scale=(30.0, 15.0, 8.0),
    # Measured (issue 19): Bullet's inverse dynamics refuses mass_scale 27.29, 29.40, 30.13, ...
    # (the lowest failures of 1300 values in 1..40; 150 too), for a link inertia asymmetric by
    # 7e-15 kg*m^2; every value tried below 27.29 works, and down to 1e-12 (the reflected rotor
    # inertia keeps the joints' inertia up). A margin under 27.29, and 0.01 at the bottom.
    mass_scale_range=(0.01, 20.0),
)

SCARA = RobotSpec(
    name="SCARA",
    urdf="scara.urdf",
    joint_names=("joint1", "joint2"),
    payload_link="payload",
    restore_inertia={},
    gear_ratio=(1.0, 1.0),
    rotor_inertia=(0.0, 0.0),
    viscous_motor=(0.0, 0.0),
    viscous_link=(5.5, 5.5),
    # The paper's Section 8 plant has no Coulomb friction; a number given to the env's
    # ``coulomb_friction`` option is the level used, and ``True`` has no catalogue to draw on.
    coulomb_motor=((0.0, 0.0), (0.0, 0.0)),
    torque_limit=(50.0, 50.0),
    velocity_limit=20.0 * math.pi,
    control_hz=1000.0,
    physics_hz=10000.0,
    encoder_counts=None,
    coulomb_default=False,
    gravity_default=True,
    reference=trajectories.paper_scara,
    nominal_models=_scara_nominal_models,
    camera=Camera(target=(0.25, 0.0, 0.0), distance=1.0, yaw=0.0, pitch=-70.0),
    # About ten times SCARA's peak perturbation torque along the paper's motion (the viscous
    # friction, 5.5 N*m*s at 0.27 rad/s: about 1.5 N*m), within its 50 N*m limits.
    residual_scale=(10.0, 10.0),
    # Measured (issue 19): no Bullet failure from 1 to 1e9 (its inertias are diagonal, exactly
    # symmetric); below 0.0093 the 5.5 N*m*s/rad viscous friction on the near-massless links is
    # unstable at 10 kHz (the arm leaves its velocity limit in the first step). A margin of 5x.
    mass_scale_range=(0.05, 1000.0),
)

#: Gaz et al. 2019's joint friction parameters of the Panda, ``(p1 [N*m], p2 [s/rad],
#: p3 [rad/s])`` per joint: supplementary material Table I of C. Gaz, M. Cognetti, A. Oliva,
#: P. Robuffo Giordano, A. De Luca, "Dynamic Identification of the Franka Emika Panda Robot With
#: Retrieval of Feasible Parameters Using Penalty-Based Optimization", IEEE RA-L 4(4), 2019
#: (repository marcocognetti/FrankaEmikaPandaDynModel, GPL-3.0; the published values are used,
#: none of its code).
PANDA_FRICTION: tuple[tuple[float, float, float], ...] = (
    (0.54615, 5.1181, 0.039533),
    (0.87224, 9.0657, 0.025882),
    (0.64068, 10.136, -0.04607),
    (1.2794, 5.5903, 0.036194),
    (0.83904, 8.3469, 0.026226),
    (0.30301, 17.133, -0.021047),
    (0.56489, 10.336, 0.0035526),
)

#: Franka's "ready" pose, the Panda's home pose and the start of its default reference, rad.
PANDA_HOME: tuple[float, ...] = (
    0.0,
    -math.pi / 4,
    0.0,
    -3 * math.pi / 4,
    0.0,
    math.pi / 2,
    math.pi / 4,
)

#: The Panda's default controller gains, by the paper's own procedure (as for the SCARA): the
#: pole ``lambda_d`` by eq. (47) with the 1 ms control period as the dominant delay
#: (``1 / (15 * 1 ms) = 66.7`` rad/s), and robust gains of three times the peak ``|Psi|`` of
#: eq. (2) for the ``"rigid"`` nominal model along the default reference tracked exactly
#: (:func:`peak_perturbation`: gravity, Coriolis terms and Gaz et al.'s friction through
#: ``M^-1``): peaks 5.66, 14.8, 6.99, 46.9, 132, 89.2, 412 rad/s^2 on joints 1-7, gains 17, 45,
#: 21, 141, 396, 268, 1236 rad/s^2. The closed loop's measured peak ``|Psi|`` on Panda-v0 stays
#: below these (``tests/env/test_panda.py``). The ``"diagonal"`` model's peaks (1.39, 8.54,
#: 5.25, 24.5, 76.0, 82.5, 183 rad/s^2) are below a third of them too.
PANDA_GAINS: dict[str, Any] = {
    "lambda_d": 1000.0 / 15.0,
    "robust_gain": (17.0, 45.0, 21.0, 141.0, 396.0, 268.0, 1236.0),
}


def panda() -> RobotSpec:
    """The Panda's spec (``Panda-v0``), built on first use and kept.

    ``assets/panda.urdf`` (``scripts/generate_panda_urdf.py``, Gaz et al. 2019's identified
    dynamics), the datasheet's limits (torque 87, 87, 87, 87, 12, 12, 12 N*m; positions; speeds
    2.175 rad/s on joints 1-4 and 2.61 on 5-7), Gaz et al.'s friction (:data:`PANDA_FRICTION`),
    control at 1 kHz (Franka's torque interface), physics at 4 kHz, gravity on. Sensing: ideal
    positions (Franka publishes no encoder resolution), no gear ratios (Franka publishes none:
    1, so the tachometer ripple has ``tachometer_segments`` periods per joint revolution).
    Built lazily: importing the package parses no URDF.
    """
    if not _BUILT:
        _BUILT.append(_build_panda())
    return _BUILT[0]


#: The Panda's spec once :func:`panda` has built it.
_BUILT: list[RobotSpec] = []


def _build_panda() -> RobotSpec:
    from smcspo_gym.sim.simulator import asset_path

    return RobotSpec.from_urdf(
        asset_path("panda.urdf"),
        name="Panda",
        joints=tuple(f"panda_joint{i}" for i in range(1, 8)),
        sigmoid_friction=PANDA_FRICTION,
        control_hz=1000.0,
        physics_hz=4000.0,
        encoder_counts=None,
        gravity=True,
        home=PANDA_HOME,
        payload_link="panda_link8",
        camera=Camera(target=(0.0, 0.0, 0.5), distance=2.0, yaw=50.0, pitch=-20.0),
        lambda_d=PANDA_GAINS["lambda_d"],
        robust_gain=PANDA_GAINS["robust_gain"],
    )


class Arms(Mapping[str, RobotSpec]):
    """The built-in arms by name, each built when first looked up (the Panda parses a URDF)."""

    def __init__(self, builders: Mapping[str, Callable[[], RobotSpec]]) -> None:
        self._builders = dict(builders)

    def __getitem__(self, name: str) -> RobotSpec:
        return self._builders[name]()

    def __iter__(self) -> Iterator[str]:
        return iter(self._builders)

    def __contains__(self, name: object) -> bool:
        return name in self._builders  # without building the arm

    def __len__(self) -> int:
        return len(self._builders)

    def __repr__(self) -> str:
        return f"Arms({list(self._builders)})"


#: The built-in arms by name: ``"PUMA560"``, ``"SCARA"``, ``"Panda"``.
ROBOTS: Mapping[str, RobotSpec] = Arms(
    {"PUMA560": lambda: PUMA560, "SCARA": lambda: SCARA, "Panda": panda}
)


def __getattr__(name: str) -> Any:
    """``PANDA``, built on first access (:func:`panda`)."""
    if name == "PANDA":
        return panda()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
