"""ArmTrackingEnv: one Gymnasium env class for every arm (the paper's, the Panda, any URDF).

Arms differ in data (a :class:`~smcspo_gym.envs.robots.RobotSpec`, a nominal model and a
reference trajectory), not in subclasses. See :class:`ArmTrackingEnv` for the documentation.
"""

from __future__ import annotations

import collections
import copy
import dataclasses
import math
import os
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from agents.inertia import solver_for
from smcspo_gym.envs import trajectories
from smcspo_gym.envs.failures import speed_failure
from smcspo_gym.envs.options import EnvOptions, reset_options
from smcspo_gym.envs.robots import ROBOTS, RobotSpec
from smcspo_gym.envs.sensors import Encoder, Tachometer
from smcspo_gym.envs.urdf_stages import check_user_models
from smcspo_gym.sim.simulator import Simulator

#: The package's own trajectory types, checked once at reset: finite arrays of shape (n,) by
#: construction, so the per-step checks of a user callable are skipped for them.
_TRUSTED_TRAJECTORIES = (trajectories.Harmonic, trajectories.RandomHarmonic)

#: The per-joint arrays of ``info`` after a reset, and after a step.
_STATE_KEYS = ("q", "qd", "q_ref", "qd_ref", "qdd_ref")
_STEP_KEYS = (*_STATE_KEYS, "torque", "perturbation")


def resolve_robot(robot: str | RobotSpec) -> RobotSpec:
    """A robot name (a key of :data:`ROBOTS`) or a RobotSpec, as a RobotSpec."""
    if isinstance(robot, str):
        if robot not in ROBOTS:
            raise ValueError(f"robot must be one of {sorted(ROBOTS)}, got {robot!r}")
        return ROBOTS[robot]
    if not isinstance(robot, RobotSpec):
        raise TypeError(f"robot must be a robot name or a RobotSpec, got {robot!r}")
    return robot


class ArmTrackingEnv(gym.Env):
    """Joint-space trajectory tracking of a robot arm under position-only sensing.

    ## Description
    An arm of ``n`` revolute joints, simulated in PyBullet, tracks a reference ``q_ref(t)`` with
    joint torques, seeing measured positions only (the setting of Moura, Elmali and Olgac 1997).
    Everything that differs per arm is data in its :class:`~smcspo_gym.envs.robots.RobotSpec`:
    the URDF, the drive (friction, rotor inertia, gear ratios), the sensing, the rates, the
    torque and velocity limits, the default reference and the controllers' nominal models
    (``env.unwrapped.nominal_model``). The registered ids are ``SCARA-v0`` (the paper's Section
    8), ``PUMA560-v0`` (Section 9) and ``Panda-v0`` (``docs/panda.md``); ``RobotSpec.from_urdf``
    and ``smcspo_gym.register_arm`` make any other arm an id (``docs/arms.md``). Each control
    step holds the torque for ``physics_hz / control_hz`` physics substeps (``env.unwrapped.dt``
    is the control period). The figures per arm are in ``docs/environments.md``.

    ## Action Space
    ``Box(-limit, limit, (n,), float64)``: joint torques in N*m, the spec's ``torque_limit``.
    Torques outside the limits are clipped; ``info["torque"]`` is the applied torque. A
    non-finite action, or one of the wrong shape, raises ``ValueError``. With
    ``actuator_time_constant`` the motor torque lags the command inside the substeps.

    ## Observation Space
    ``Box(-inf, inf, (4n,), float64)``: ``[q_measured, q_ref, qd_ref, qdd_ref]`` in rad, rad/s
    and rad/s^2; ``q_measured`` is quantised by the encoder if the arm has one
    (``encoder_counts``), else ideal. With ``velocity_sensor=True`` a tachometer reading is
    appended, ``(5n,)``. With ``measurement_delay = d`` the measured parts are ``d`` control
    steps old; the reference parts are not delayed.

    ## Rewards
    ``reward = reward_tracking + reward_torque (+ reward_torque_change)``, each term in ``info``,
    with ``x = sum((q - q_ref)^2) / reward_error_scale^2`` on the true ``q``:
    ``reward_tracking = -log(1 + x)`` (``reward_shape="log"``, the default) or ``-x``
    (``"quadratic"``); ``reward_torque = -reward_torque_weight * sum((u / limit)^2)``;
    ``reward_torque_change = -torque_change_penalty * sum(((u_k - u_(k-1)) / limit)^2)``, added
    only when its weight is not 0 (the default), 0 on an episode's first step.

    ``info`` holds the true state ``q``, ``qd``, the reference ``q_ref``, ``qd_ref``,
    ``qdd_ref``, ``time`` and, after a step, ``torque``, the reward terms and ``perturbation``:
    the true ``Psi`` of eq. (2), rad/s^2, over the control step, ``(qd[k+1] - qd[k]) / dt -
    (I(q[k])^-1 + I(q[k+1])^-1) u / 2``, all that the nominal model ``I`` leaves out.
    ``env.unwrapped.inverse_dynamics(q, qd, qdd)`` is the torque the simulated plant needs.

    ## Starting State
    ``reset(seed=...)`` rebuilds the PyBullet world and puts the arm at the reference's start
    plus ``initial_offset``, at the reference's velocity. Randomness (encoder noise, a reference
    with ``reset(rng)``, tachometer phases) comes from the env's ``np_random``. ``reset(options=)``
    takes ``initial_offset``, ``trajectory`` and ``payload_kg``.

    ## Episode End
    ``truncated`` after ``episode_seconds`` (or ``gym.make``'s ``max_episode_steps``; both given
    must agree; see :mod:`smcspo_gym.envs.episode`). The env made without ``gym.make`` never
    truncates. ``terminated``, with ``info["failure"]`` saying why, if the state becomes
    non-finite, a joint leaves its position limits or exceeds its velocity limit; the
    observation is then the last valid one.

    ## Arguments
    Args:
        robot: A name of :data:`~smcspo_gym.envs.robots.ROBOTS` (``"SCARA"``, ``"PUMA560"``,
            ``"Panda"``) or a RobotSpec (e.g. ``RobotSpec.from_urdf(path)``).
        **options: The env options, each with its type, default per arm, unit and range in
            :data:`smcspo_gym.envs.options.OPTIONS` (the table of ``docs/environments.md``);
            a bad one raises ``ValueError`` naming it.

    ## Version History
    - v0: first release.
    """

    #: The class's render modes. Each instance gets its own copy (see :meth:`_instance_metadata`):
    #: ``render_fps`` is its control rate, and ``"human"`` is listed only where a display exists.
    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 30}

    def __init__(self, robot: str | RobotSpec = "PUMA560", **options: Any) -> None:
        spec = resolve_robot(robot)
        self.spec_robot = spec
        #: The validated options (:class:`~smcspo_gym.envs.options.EnvOptions`).
        self.options = EnvOptions.create(spec, **options)
        self._build(spec, self.options)

    @property
    def _init_kwargs(self) -> dict[str, Any]:
        """The constructor's arguments that rebuild this env (what pickling stores).

        The payload and reference set by ``reset(options=...)`` are included.
        """
        return {"robot": self.spec_robot, **self.options.as_kwargs()}

    def _build(self, spec: RobotSpec, opts: EnvOptions) -> None:
        """Set the env up from validated options: sensors, reference, models, spaces, world."""
        n = spec.n_joints
        self.control_hz, self.physics_hz = opts.control_hz, opts.physics_hz
        self.n_substeps, self.dt = opts.n_substeps, opts.dt
        self.episode_seconds, self.max_episode_steps = opts.episode_seconds, opts.max_episode_steps
        self.gravity = opts.gravity
        self.coulomb = opts.coulomb_levels(spec)
        self.payload_kg = opts.payload_kg
        self.encoder = Encoder(opts.encoder_counts, np.array(spec.gear_ratio))
        self.encoder_noise = opts.encoder_noise
        self.measurement_delay = opts.measurement_delay
        #: The last ``measurement_delay + 1`` sensor readings (``None`` without a delay).
        self._readings: collections.deque[tuple[list[float], list[float]]] | None = None
        self.velocity_sensor = opts.velocity_sensor
        gears = np.array(spec.gear_ratio)
        self.tachometer = Tachometer(opts.tachometer_ripple, gears, spec.tachometer_segments)
        self.initial_offset = np.array(opts.initial_offset)
        self.reward_error_scale = opts.reward_error_scale
        self.reward_torque_weight = opts.reward_torque_weight
        self.torque_change_penalty = opts.torque_change_penalty
        self._last_torque: list[float] | None = None  # the previous control step's torque
        self._log_reward = opts.reward_shape == "log"
        self.render_mode = opts.render_mode
        self.trajectory = spec.reference() if opts.trajectory is None else opts.trajectory
        self._reset_trajectory(self.trajectory, np.random.default_rng(0))
        start = self._start_state(self.trajectory, self.initial_offset, limits=None)

        self.nominal_models = dict(spec.nominal_models(spec))
        self.nominal_model = next(iter(self.nominal_models.values()))
        check_user_models(self.nominal_models, start[0] if spec.home is None else spec.home)

        self._vmax = list(spec.velocity_limits)
        self.torque_limit = np.array(spec.torque_limit, dtype=float)
        self._limit_list = self.torque_limit.tolist()
        self._action_shape = (n,)
        self._n = n
        self.action_space = spaces.Box(-self.torque_limit, self.torque_limit, dtype=np.float64)
        obs_dim = (5 if self.velocity_sensor else 4) * n
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(obs_dim,), dtype=np.float64)

        self.sim = Simulator(
            spec,
            physics_hz=self.physics_hz,
            gravity=self.gravity,
            viscous=spec.viscous if opts.viscous_friction else None,
            coulomb=self.coulomb,
            armature=spec.reflected_inertia if opts.armature else None,
            sigmoid_friction=(
                None
                if spec.sigmoid_friction is None or not opts.sigmoid_friction
                else np.array(spec.sigmoid_friction)
            ),
            payload_kg=self.payload_kg,
            actuator_time_constant=opts.actuator_time_constant,
            mass_scale=opts.mass_scale,
            gui=self.render_mode == "human",
        )
        self._obs = np.zeros(obs_dim)
        self._t = 0.0
        # The true state and the nominal inverse inertia at it, in plain floats: the env never
        # hands these lists out, so nothing a user does to an info array can change them.
        self._q = [0.0] * n
        self._qd = [0.0] * n
        self._inv_nominal = np.eye(n).tolist()
        self._needs_reset = True
        self._closed = False
        # Check the initial state against the URDF's joint limits now, not at the first reset.
        self.sim.reset(*start)
        try:
            self._start_state(
                self.trajectory, self.initial_offset, limits=(self.sim.lower, self.sim.upper)
            )
        except ValueError:
            self.sim.close()
            raise
        self.metadata = self._instance_metadata()

    # ------------------------------------------------------------------ helpers
    def _instance_metadata(self) -> dict[str, Any]:
        """This instance's metadata: a copy of the class's, never the class dict itself.

        - ``render_fps`` is ``control_hz``: ``render()`` shows the arm after each control step,
          so a video of one frame per step (Gymnasium's ``RecordVideo``) plays in real time.
        - ``render_modes`` lists the modes this instance could be made in here: ``"human"``
          (PyBullet's GUI) only when a display is set (``DISPLAY``) or the instance is itself
          ``"human"``. Without a display, making a ``"human"`` env raises ``ValueError``, so it is
          not offered (this is what lets ``check_env`` pass headless).
        """
        metadata = dict(type(self).metadata)
        hz = self.control_hz
        metadata["render_fps"] = int(hz) if float(hz).is_integer() else hz
        modes = list(metadata["render_modes"])
        if self.render_mode != "human" and not os.environ.get("DISPLAY"):
            modes.remove("human")
        metadata["render_modes"] = modes
        return metadata

    def _set_episode_steps(self, steps: int) -> None:
        """Set the episode length to ``steps`` control steps (``gym.make(max_episode_steps=)``)."""
        self.max_episode_steps = int(steps)
        self.episode_seconds = int(steps) / self.control_hz
        self.options = dataclasses.replace(self.options, episode_seconds=self.episode_seconds)

    @staticmethod
    def _reset_trajectory(trajectory: Any, rng: np.random.Generator) -> None:
        reset = getattr(trajectory, "reset", None)
        if callable(reset):
            reset(rng)

    def _start_state(
        self,
        trajectory: Any,
        offset: np.ndarray,
        limits: tuple[np.ndarray, np.ndarray] | None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """The initial state ``(q_ref(0) + offset, qd_ref(0))``, checked; raises naming the cause.

        Checks the reference's output, its start speed against the robot's velocity limit and,
        given the joint limits, the start position against them, blaming the reference or the
        offset, whichever puts the joint outside.
        """
        spec = self.spec_robot
        q_ref, qd_ref, _ = trajectories.evaluate(trajectory, 0.0, spec.n_joints)
        for j, (v, vmax) in enumerate(zip(qd_ref, spec.velocity_limits)):
            if abs(v) > vmax:
                raise ValueError(
                    f"the reference starts {spec.joint_names[j]} at {v:.4g} rad/s, beyond the "
                    f"arm's velocity limit of {vmax:.4g} rad/s: the reference is too fast"
                )
        q0 = q_ref + offset
        if limits is not None:
            lower, upper = limits
            for j in range(spec.n_joints):
                if lower[j] <= q0[j] <= upper[j]:
                    continue
                where = f"outside its limits [{lower[j]:.4g}, {upper[j]:.4g}] rad"
                if not lower[j] <= q_ref[j] <= upper[j]:
                    detail = f"the reference starts {spec.joint_names[j]} at {q_ref[j]:.4g} rad, "
                    if offset[j]:
                        detail += f"and initial_offset adds {offset[j]:.4g} rad; "
                    raise ValueError(detail + where)
                raise ValueError(
                    f"initial_offset puts {spec.joint_names[j]} at {q0[j]:.4g} rad, {where} "
                    f"(reference start {q_ref[j]:.4g} rad + offset {offset[j]:.4g} rad)"
                )
        return q0, qd_ref

    def _reference(self, t: float) -> list[float]:
        """``q_ref, qd_ref, qdd_ref`` at ``t`` as one flat list of ``3n`` plain floats.

        The trajectory is fully validated at reset; here its output is shape- and
        finiteness-checked, with :func:`trajectories.evaluate` naming any fault.
        """
        trajectory = self.trajectory
        if type(trajectory) in _TRUSTED_TRAJECTORIES:
            return trajectory.values(t)  # finite, of length 3n by construction
        n = self.spec_robot.n_joints
        try:
            parts = [np.asarray(x, float) for x in trajectory(t)]
        except (TypeError, ValueError):
            parts = []
        if len(parts) == 3 and all(part.shape == (n,) for part in parts):
            values = np.concatenate(parts).tolist()
            if math.isfinite(sum(values)):
                return values
        ref = trajectories.evaluate(trajectory, t, n)  # raises, naming what is wrong
        return np.concatenate(ref).tolist()

    def _observe(self, ref: list[float], q: list[float], qd: list[float]) -> list[float]:
        """The observation at the true state ``(q, qd)``, as plain floats.

        Takes one sensor reading (with its noise draw); with a measurement delay, the reading
        ``measurement_delay`` calls old is observed instead (the first one until then).
        """
        if self.encoder_noise:
            noise = self.np_random.normal(0.0, self.encoder_noise, self._n).tolist()
            position = self.encoder.read_values(q, noise)
        else:
            position = self.encoder.read_values(q)
        velocity = (
            self.tachometer.read(np.array(q), np.array(qd)).tolist() if self.velocity_sensor else []
        )
        if self._readings is not None:
            self._readings.append((position, velocity))
            position, velocity = self._readings[0]
        return position + ref + velocity

    def _perturbation(self, q: list[float], qd: list[float], torque: list[float]) -> list[float]:
        """The true ``Psi`` of eq. (2) over the step that ended at ``(q, qd)``.

        ``(qd[k+1] - qd[k]) / dt`` minus the trapezoid of the nominal accelerations ``I(q)^-1 u``
        at both ends of the step, each solved by the nominal model's cached factor (the one at
        ``q[k]`` was made the step before; no inverse is formed).
        """
        solver = self._nominal_solver
        half = [0.5 * u for u in torque]
        start = solver.solve(self._q, half)
        end = solver.solve(q, half)
        hz = self.control_hz
        return [(v1 - v0) * hz - (a + b) for v1, v0, a, b in zip(qd, self._qd, start, end)]

    def _info(self, values: list[float], keys: tuple[str, ...]) -> dict[str, Any]:
        """``time``, and ``keys`` as arrays of ``n`` taken in turn from ``values``.

        The arrays are views of one new buffer: one numpy call, not one per key.
        """
        buffer = np.array(values)
        n = self._n
        info: dict[str, Any] = {"time": self._t}
        for k, key in enumerate(keys):
            info[key] = buffer[k * n : (k + 1) * n]
        return info

    def _failure(self, ql: list[float], qdl: list[float]) -> str | None:
        for qj, qdj, lo, hi, vmax in zip(ql, qdl, self._lower, self._upper, self._vmax):
            if not (lo <= qj <= hi and -vmax <= qdj <= vmax):  # also false for a NaN
                break
        else:
            return None
        if not math.isfinite(sum(ql) + sum(qdl)):
            return "non-finite state: the physics diverged"
        names = self.spec_robot.joint_names
        for j, (qj, qdj, lo, hi, vmax) in enumerate(
            zip(ql, qdl, self._lower, self._upper, self._vmax)
        ):
            if not lo <= qj <= hi:
                return f"{names[j]} left its limits [{lo:.4g}, {hi:.4g}] rad: q = {qj:.4g}"
            if abs(qdj) > vmax:
                return speed_failure(names[j], qdj, vmax)
        raise AssertionError("unreachable")  # pragma: no cover

    def _check_action(self, action: Any) -> list[float]:
        """The action as clipped torques in plain floats, or a ``ValueError`` naming the fault."""
        if type(action) is np.ndarray and action.shape == self._action_shape:
            values = action.tolist()
            if action.dtype.kind == "f" and math.isfinite(sum(values)):
                # Fast path in plain floats (this runs at every control step). For a finite x,
                # the same float as min(max(x, -lim), lim).
                return [
                    x if -lim <= x <= lim else (lim if x > lim else -lim)
                    for x, lim in zip(values, self._limit_list)
                ]
        shape = self.action_space.shape
        if isinstance(action, np.ndarray) and action.dtype.kind not in "biuf":
            raise ValueError(
                f"action must be {shape} real joint torques in N*m, got dtype {action.dtype}"
            )
        try:
            a = np.asarray(action)
        except (TypeError, ValueError):
            a = None
        if a is None or a.dtype.kind not in "biuf":
            raise ValueError(
                f"action must be {shape} real joint torques in N*m, got {action!r}"
            ) from None
        a = a.astype(float)
        if a.shape != shape:
            raise ValueError(
                f"action must have shape {shape} (joint torques in N*m), got shape {a.shape}"
            )
        bad = np.flatnonzero(~np.isfinite(a))
        if bad.size:
            j = int(bad[0])
            raise ValueError(
                f"action for {self.spec_robot.joint_names[j]} (index {j}) is {a[j]}: torques "
                "must be finite"
            )
        return np.clip(a, -self.torque_limit, self.torque_limit).tolist()

    # ------------------------------------------------------------------ Gymnasium API
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Rebuild the world and put the arm at the reference's start (plus ``initial_offset``).

        Options:
            initial_offset: Overrides the constructor's for this episode, rad.
            trajectory: Replaces the reference from this episode on.
            payload_kg: Replaces the payload from this episode on, kg.

        Raises:
            ValueError: For an unknown option or a bad value, naming it.
        """
        if self._closed:
            raise RuntimeError("this env is closed; make a new one")
        changes = reset_options(options)
        spec = self.spec_robot
        # Everything that can fail is checked before anything changes: a reset that raises
        # leaves the env exactly as it was.
        new = self.options.replace(spec, **changes) if changes else self.options
        trajectory = self.trajectory if "trajectory" not in changes else new.trajectory
        offset = np.array(new.initial_offset)
        if "trajectory" in changes or "initial_offset" in changes:
            try:  # a stateful reference (reset(rng)) is drawn on a copy, not on the one in use
                probe = copy.deepcopy(trajectory)
                self._reset_trajectory(probe, np.random.default_rng(0))
            except Exception:  # noqa: BLE001 - an uncopyable reference is checked as it is
                probe = trajectory
            self._start_state(probe, offset, limits=(self.sim.lower, self.sim.upper))
        saved = (self.options, self.trajectory, self.payload_kg)
        try:
            return self._start_episode(seed, new, trajectory, offset, "payload_kg" in changes)
        except BaseException:
            # A reference whose start depends on its random draw can still fail here: the
            # options, the reference and the payload go back to what they were.
            self.options, self.trajectory, self.payload_kg = saved
            self.sim.payload_kg = self.payload_kg
            self._needs_reset = True
            raise

    def _start_episode(
        self,
        seed: int | None,
        new: EnvOptions,
        trajectory: Any,
        offset: np.ndarray,
        payload_changed: bool,
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """The part of :meth:`reset` after every check: commit the options and rebuild the world."""
        n = self.spec_robot.n_joints
        self._needs_reset = True
        super().reset(seed=seed)
        if payload_changed:
            self.payload_kg = self.sim.payload_kg = new.payload_kg
        # The offset is for this episode only; the payload and the trajectory stay.
        self.options = dataclasses.replace(new, initial_offset=self.options.initial_offset)
        self.trajectory = trajectory
        self._reset_trajectory(self.trajectory, self.np_random)
        self.tachometer.reset(self.np_random)
        self._t = 0.0
        self._last_torque = None
        ref = self._reference(0.0)
        self.sim.reset(np.array(ref[:n]) + offset, np.array(ref[n : 2 * n]))
        self._lower, self._upper = self.sim.lower.tolist(), self.sim.upper.tolist()
        q, qd = self.sim.joint_state()
        failure = self._failure(q, qd)
        if failure is not None:
            raise ValueError(f"the initial state is invalid: {failure}")
        self._q, self._qd = q, qd
        self._nominal_solver = solver_for(self.nominal_model)
        self._nominal_solver.factor(q)  # a model that is not SPD at the start fails here, named
        if self.measurement_delay:
            self._readings = collections.deque(maxlen=self.measurement_delay + 1)
        self._obs = self._observe(ref, q, qd)
        self._needs_reset = False
        return np.array(self._obs), self._info(q + qd + ref, _STATE_KEYS)

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Apply joint torques for one control period; see the class docstring."""
        if self._closed:
            raise RuntimeError("this env is closed; make a new one")
        if self._needs_reset:
            raise RuntimeError("call reset() before step()")
        torque = self._check_action(action)
        t = self._t + self.dt
        ref = self._reference(t)  # before the physics: a bad reference stops here
        q, qd = self.sim.step(torque, self.n_substeps)
        failure = self._failure(q, qd)
        self._t = t
        if failure is None:
            perturbation = self._perturbation(q, qd, torque)
            self._q, self._qd = q, qd
            self._obs = self._observe(ref, q, qd)
        else:
            # Info and reward keep the last valid state; the perturbation is meaningless.
            perturbation = [0.0] * len(q)
            self._needs_reset = True
        scale = self.reward_error_scale
        reward_tracking = -sum([((a - r) / scale) ** 2 for a, r in zip(self._q, ref)])
        if self._log_reward:
            reward_tracking = -math.log1p(-reward_tracking)
        reward_torque = -self.reward_torque_weight * sum(
            [(u / lim) ** 2 for u, lim in zip(torque, self._limit_list)]
        )
        reward = reward_tracking + reward_torque
        previous = torque if self._last_torque is None else self._last_torque
        self._last_torque = torque
        reward_torque_change = 0.0
        if self.torque_change_penalty:
            reward_torque_change = -self.torque_change_penalty * sum(
                [((u - p) / lim) ** 2 for u, p, lim in zip(torque, previous, self._limit_list)]
            )
            reward = reward + reward_torque_change
        info = self._info(self._q + self._qd + ref + torque + perturbation, _STEP_KEYS)
        info["reward_tracking"] = reward_tracking
        info["reward_torque"] = reward_torque
        info["reward_torque_change"] = reward_torque_change
        if failure is not None:
            info["failure"] = failure
        return (
            np.array(self._obs),
            reward,
            failure is not None,
            False,
            info,
        )

    def inverse_dynamics(self, q: Any, qd: Any, qdd: Any) -> np.ndarray:
        """The joint torque the simulated plant needs for ``qdd`` at ``(q, qd)``, N*m, shape (n,).

        From the model the physics runs, on this env's own PyBullet client: PyBullet's rigid
        body as simulated (gravity if on, ``mass_scale``, the payload) plus the drive terms that
        are on (viscous ``B qd``, reflected rotor inertia ``A qdd``, Coulomb friction opposing
        the motion; at ``qd_j = 0`` the level opposing ``qdd_j``, and none at
        ``qd_j = qdd_j = 0``): :meth:`Simulator.inverse_dynamics`. One physics step from
        ``(q, qd)`` with this torque gives ``qdd`` (``tests/env/test_inverse_dynamics.py``).
        It is the motor torque: with ``actuator_time_constant`` the command must lead it.

        Args:
            q: Joint positions, rad, (n,).
            qd: Joint velocities, rad/s, (n,).
            qdd: Joint accelerations, rad/s^2, (n,).

        Raises:
            ValueError: For an argument of the wrong shape or a non-finite one.
        """
        if self._closed:
            raise RuntimeError("this env is closed; make a new one")
        return self.sim.inverse_dynamics(q, qd, qdd)

    def render(self) -> np.ndarray | None:
        """An RGB frame (``"rgb_array"``), or nothing (``"human"``: the GUI shows the arm)."""
        if self._closed:
            raise RuntimeError("this env is closed; make a new one")
        if self.render_mode != "rgb_array":
            return None
        return self.sim.render(480, 360, **self.spec_robot.camera.as_kwargs())

    def close(self) -> None:
        """Disconnect this env's PyBullet client. Safe to call twice."""
        if hasattr(self, "sim"):
            self.sim.close()
        self._closed = True

    # ------------------------------------------------------------------ pickling
    def __getstate__(self) -> dict[str, Any]:
        """Pickle what rebuilds this env, not the episode in progress.

        A copy (``pickle``, ``copy.deepcopy``, a vector env's worker) is this env as it was made:
        the constructor arguments, the episode length and the ``spec``, in a new PyBullet world
        that has not been reset, so its ``step`` raises until ``reset()`` is called. The episode
        (state, time, RNG, tachometer phases) is not restored: a PyBullet world cannot be
        pickled, and ``resetJointState`` into a world that has run has been reported not to be
        deterministic (bullet3 issue #2442), so a "resumed" copy would not be exact.
        Reset options given since (``trajectory``, ``payload_kg``) are carried over: the copy is
        made from the env's current options.
        """
        return {
            "init_kwargs": self._init_kwargs,
            "max_episode_steps": self.max_episode_steps,
            "spec": self.spec,
        }

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__init__(**state["init_kwargs"])  # type: ignore[misc]
        steps = state.get("max_episode_steps", self.max_episode_steps)
        if steps != self.max_episode_steps:  # set by gym.make(..., max_episode_steps=)
            self._set_episode_steps(steps)
        self.spec = state.get("spec")
