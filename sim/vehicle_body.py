"""The AUV's body in MuJoCo, obeying the Fossen model of the *truth* parameter set.

How each term of the Fossen equation reaches MuJoCo, and why:

* Rigid body (M_RB, C_RB), gravity at CG, contacts: MuJoCo itself (free joint, body origin at CO,
  inertial frame at CG, capsule hull for collisions).
* Added mass.  MuJoCo's fluid model has no added-mass inertia, and a free joint's translational
  DOFs are in the world frame, so ``dof_armature`` can add body-frame added mass only to the
  rotational DOFs (which *are* body-frame): those get K_ṗ, M_q̇, N_ṙ.  For translation a welded
  massless-in-gravity child body at CO carries the *largest* translational added mass
  A_iso = max(X_u̇, Y_v̇, Z_ẇ) — isotropic, hence correct at every heading, with its Coriolis
  term exact.  The axes that have less added mass (surge) get the difference back as a force
  +(A_iso − A_ii) ν̇_i computed from the previous step's acceleration.  Feeding back acceleration
  is what makes Gazebo's plugin unstable (gz-sim #1462) when it *adds* mass comparable to the
  rigid mass; here it *removes* mass, and the fixed-point iteration's ratio
  (A_iso − A_ii)/(m + A_iso) ≈ 0.45 < 1 converges within a few 2 ms steps.
* C_A(ν_r)ν_r (Munk moment), damping D(ν_r)ν_r, buoyancy with the surface: computed by
  ``icedock.vehicle.model`` from the truth parameters and applied each step as an external
  wrench on the child body, whose CoM is CO, so no lever-arm conversion is needed.
* Thrusters: ``general`` actuators on sites, ``filterexact`` first-order lag with the truth time
  constant, gain = truth max thrust, control clamped to [−1, 1] (saturation).
"""

from __future__ import annotations

import mujoco
import numpy as np
from icedock.sim import frames
from icedock.sim.frames import fmt_vec
from icedock.vehicle import model as fossen
from icedock.vehicle.model import VehicleState
from icedock.vehicle.params import VehicleParams

BODY = "auv"
ADDED_MASS_BODY = "auv_added_mass"


def isotropic_added_mass(p: VehicleParams) -> float:
    """A_iso, kg: the largest translational added mass, carried by the welded child body (see
    the module docstring)."""
    return float(max(p.added_mass[:3]))


def body_xml(p: VehicleParams, position_ned, c_b_n, extra: str = "") -> str:
    """The vehicle's ``<body>`` (FLU, origin at CO), placed at a NED pose; ``extra`` goes inside."""
    r = p.diameter / 2.0
    half = p.length / 2.0 - r
    cg = frames.frd_to_flu(p.cg)
    sites = "\n".join(
        f'    <site name="thr_{t.name}" pos="{fmt_vec(frames.frd_to_flu(t.position))}" '
        'size="0.02" group="4" rgba="1 .5 0 1"/>'
        for t in p.thrusters
    )
    pose = (
        f'pos="{fmt_vec(frames.ned_to_mj(position_ned))}" '
        f'quat="{fmt_vec(frames.quat_mj_from_c_b_n(c_b_n))}"'
    )
    hull = (
        f'<geom name="hull" type="capsule" fromto="{-half} 0 0 {half} 0 0" size="{r}" '
        'rgba="0.95 0.75 0.1 1" friction="0.3 0.005 0.0001"/>'
    )
    nose_mark = (
        f'<geom name="nose_mark" type="sphere" pos="{half + r * 0.7} 0 0" size="{r * 0.35}" '
        'rgba="0.1 0.1 0.1 1" contype="0" conaffinity="0"/>'
    )
    return f"""
  <body name="{BODY}" {pose}>
    <freejoint name="{BODY}"/>
    <inertial pos="{fmt_vec(cg)}" mass="{p.mass:.9g}" diaginertia="{fmt_vec(p.inertia)}"/>
    {hull}
    {nose_mark}
    <body name="{ADDED_MASS_BODY}" gravcomp="1">
      <inertial pos="0 0 0" mass="{isotropic_added_mass(p):.9g}" diaginertia="1e-6 1e-6 1e-6"/>
    </body>
{sites}
{extra}
  </body>"""


def actuators_xml(p: VehicleParams) -> str:
    """The thrusters' ``<general>`` actuators (for ``<actuator>``): a first-order lag of each
    time constant, gain its max thrust, control clamped to [−1, 1]."""
    return "\n".join(
        f'  <general name="{t.name}" site="thr_{t.name}" dyntype="filterexact" '
        f'dynprm="{t.time_constant:.9g}" '
        f'gainprm="{t.max_thrust:.9g}" ctrllimited="true" ctrlrange="-1 1" '
        f'gear="{fmt_vec(frames.frd_to_flu(t.direction))} 0 0 0"/>'
        for t in p.thrusters
    )


class HydroBody:
    """Applies the truth-parameter hydrodynamics to the MuJoCo vehicle body every physics step."""

    def __init__(self, model: mujoco.MjModel, truth: VehicleParams, water_density: float):
        self.p = truth
        self.rho = water_density
        self.body = model.body(BODY).id
        self.child = model.body(ADDED_MASS_BODY).id
        jnt = model.joint(BODY)
        self.qpos = int(jnt.qposadr[0])
        self.dof = int(jnt.dofadr[0])
        self.added = np.asarray(truth.added_mass, dtype=float)
        self.a_iso = isotropic_added_mass(truth)
        model.dof_armature[self.dof + 3 : self.dof + 6] = self.added[3:]
        self.actuators = np.array([model.actuator(t.name).id for t in truth.thrusters])
        self.current_ned = np.zeros(3)

    # ------------------------------------------------------------------ truth readout
    def rotation(self, data: mujoco.MjData) -> np.ndarray:
        """C_b^n (FRD → NED)."""
        return frames.c_b_n_from_mj(data.xmat[self.body].reshape(3, 3))

    def state(self, data: mujoco.MjData) -> VehicleState:
        """The true state in icedock frames: CO in NED, C_b^n, ν in FRD and each thruster's present
        thrust, N."""
        r_mj = data.xmat[self.body].reshape(3, 3)
        v_flu = r_mj.T @ data.qvel[self.dof : self.dof + 3]
        w_flu = data.qvel[self.dof + 3 : self.dof + 6]
        nu = np.concatenate([frames.flu_to_frd(v_flu), frames.flu_to_frd(w_flu)])
        thrust = data.actuator_force[self.actuators].copy()
        return VehicleState(
            frames.mj_to_ned(data.xpos[self.body]), frames.c_b_n_from_mj(r_mj), nu, thrust
        )

    # ------------------------------------------------------------------ forces
    def apply(self, data: mujoco.MjData) -> None:
        """Write this step's hydrodynamic wrench into ``xfrc_applied`` (world frame, at CO).

        Computed in the MuJoCo body frame (FLU) directly: FRD → FLU is a proper rotation and the
        added mass and damping are diagonal, so the Fossen terms (cross products, |ν|ν) keep
        their form in it, and no per-step frame conversion is needed.  This runs at 500 Hz.
        """
        cross = fossen.cross
        r = data.xmat[self.body].reshape(3, 3)
        dof = self.dof
        w = data.qvel[dof + 3 : dof + 6]
        v = r.T @ data.qvel[dof : dof + 3]
        v_dot = r.T @ data.qacc[dof : dof + 3] - cross(
            w, v
        )  # from the acceleration of the last step
        v_c = r.T @ frames.ned_to_mj(self.current_ned)
        nu = np.concatenate([v, w])
        # translational added mass: the true −M_A,t(v̇ + ω×v_c) (its Coriolis part is in
        # hydrodynamic_wrench) minus what the isotropic child already gives, −A_iso(v̇ + ω×v)
        corr = -self.added[:3] * (v_dot + cross(w, v_c)) + self.a_iso * (v_dot + cross(w, v))
        wrench = fossen.hydrodynamic_wrench_body(self.p, nu - np.concatenate([v_c, np.zeros(3)]))
        wrench[:3] += corr
        force, moment = r @ wrench[:3], r @ wrench[3:]
        position = frames.mj_to_ned(data.xpos[self.body])
        if fossen.fully_submerged(self.p, position, r[2, 0]):
            force[2] += self.p.buoyancy(self.rho)  # straight up in the NWU world, at CO
        else:
            b = fossen.buoyancy_wrench(self.p, position, frames.c_b_n_from_mj(r), self.rho)
            force += r @ frames.frd_to_flu(b[:3])
            moment += r @ frames.frd_to_flu(b[3:])
        data.xfrc_applied[self.child, :3] = force
        data.xfrc_applied[self.child, 3:] = moment
