"""The integration loop of ``integrator.c`` in plain Python over the NumPy
reference of the recursion (``derivation.reference``).

It is the test oracle of the compiled loop: the same stage inputs (hinge
torques from the references at the stage time, controller torque, gravity at
C, the external force rotated into B), the same classic RK4 and the same
shadow-set switch after each full step.  Slow (pure Python per stage), so it
serves short runs in tests only.
"""

from __future__ import annotations

import numpy as np

from kanechain.derivation.reference import accelerations, energy_momentum, mrp_rate, mrp_to_dcm
from kanechain.scenario import Scenario
from kanechain.scenario.controller import mrp_subtract, torque
from kanechain.scenario.profiles import evaluate


class ReferenceLoop:
    def __init__(self, scenario: Scenario):
        if any(b.hinge.locked for b in scenario.bodies()):
            raise ValueError("the NumPy reference has no locked hinges")
        self.scn = scenario
        self.model = scenario.model
        self.n = scenario.model.n_total
        self.segments = scenario.reference_segments()
        bodies = scenario.bodies()
        self.k = np.array([b.hinge.k for b in bodies])
        self.c = np.array([b.hinge.c for b in bodies])
        self.u_motor = np.array([b.hinge.u_motor for b in bodies])
        self.rate_bias = np.array([b.hinge.theta_dot_ref for b in bodies])
        self.mu = scenario.gravity.mu if scenario.gravity else 0.0
        ctrl = scenario.controller
        self.gains = ctrl.gains(scenario.model) if ctrl else None
        self.L_hold = np.zeros(3)

    def split(self, x):
        n = self.n
        return x[0:3], x[3:6], x[6:9], x[9:12], x[12:12 + n], x[12 + n:12 + 2 * n]

    def references(self, t):
        ref = np.array([evaluate(s, t) for s in self.segments]).reshape(self.n, 2)
        return ref[:, 0], ref[:, 1] + self.rate_bias

    def control_torque(self, sigma, omega):
        K, P = self.gains
        return torque(sigma, omega, self.scn.controller.sigma_RN, K, P)

    def derivative(self, t, x):
        r, v, sigma, omega, theta, theta_dot = self.split(np.asarray(x, float))
        th_ref, thd_ref = self.references(t)
        u = self.u_motor - self.k * (theta - th_ref) - self.c * (theta_dot - thd_ref)
        BN = mrp_to_dcm(sigma)
        L_B = self.scn.loads.L_B.copy()
        if self.gains is not None:
            L_B += self.L_hold if self.scn.controller.period > 0 else self.control_torque(sigma, omega)
        g = np.zeros(3)
        if self.mu > 0.0:
            c_B = energy_momentum(self.model, omega, theta, theta_dot).c_B
            r_CN = r + BN.T @ c_B
            g = -self.mu * r_CN / np.linalg.norm(r_CN) ** 3
        acc = accelerations(self.model, omega, theta, theta_dot, u, BN @ self.scn.loads.F_N, L_B)
        return np.concatenate([v, BN.T @ acc.rddot_BN_B + g, mrp_rate(sigma, omega),
                               acc.omegadot_BN_B, theta_dot, acc.theta_ddot])

    def rk4_step(self, t, h, x):
        k1 = self.derivative(t, x)
        k2 = self.derivative(t + 0.5 * h, x + 0.5 * h * k1)
        k3 = self.derivative(t + 0.5 * h, x + 0.5 * h * k2)
        k4 = self.derivative(t + h, x + h * k3)
        x = x + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        s2 = x[6:9] @ x[6:9]
        if s2 > 1.0:
            x[6:9] = -x[6:9] / s2
        return x

    def run(self, x0, n_steps: int, dt: float, stride: int = 1):
        """States at t = 0, stride dt, ... (n_steps a multiple of stride)."""
        x = np.array(x0, float)
        ctrl = self.scn.controller
        every = 0
        if ctrl is not None and ctrl.period > 0:
            every = round(ctrl.period / dt)
        ts, xs = [0.0], [x.copy()]
        for j in range(n_steps):
            if every and j % every == 0:
                self.L_hold = self.control_torque(x[6:9], x[9:12])
            x = self.rk4_step(j * dt, dt, x)
            if (j + 1) % stride == 0:
                ts.append((j + 1) * dt)
                xs.append(x.copy())
        return np.array(ts), np.array(xs)

    def conserved(self, t, x):
        """E_orb, H_orb_N, E_rot, H_rot_N as the spec defines them."""
        r, v, sigma, omega, theta, theta_dot = self.split(np.asarray(x, float))
        em = energy_momentum(self.model, omega, theta, theta_dot)
        NB = mrp_to_dcm(sigma).T
        r_CN, v_CN = r + NB @ em.c_B, v + NB @ em.cdot_B
        E_orb = 0.5 * em.m_sc * v_CN @ v_CN
        if self.mu > 0.0:
            E_orb -= self.mu * em.m_sc / np.linalg.norm(r_CN)
        th_ref, _ = self.references(t)
        E_rot = em.T_rot + 0.5 * float(np.sum(self.k * (theta - th_ref) ** 2))
        return dict(r_CN_N=r_CN, v_CN_N=v_CN, E_orb=E_orb, H_orb_N=em.m_sc * np.cross(r_CN, v_CN),
                    E_rot=E_rot, H_rot_N=NB @ em.H_rot_C_B,
                    sigma_BR=(mrp_subtract(sigma, self.scn.controller.sigma_RN)
                              if self.scn.controller else np.zeros(3)))
