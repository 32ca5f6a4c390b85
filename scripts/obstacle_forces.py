"""Force balance behind docs/obstacles.md, "Why agents can still enter an obstacle".

Usage: python scripts/obstacle_forces.py
Prints the peak of the β gradient force |c1β φ_β(z) n̂| over the clearance
(0, d′] for the scenarios' spacings, its value at clearance 0.1, and the
supremum of the γ gradient force c1γ φ_αL |n_{i,r}| -> c1γ a_L / sqrt(ε_L)
(φ_L tends to its attraction level a_L, eq. 5; |n_{i,r}| tends to 1/sqrt(ε_L)).
"""

import numpy as np

from flockform.potentials import phi_beta, sigma_norm_scalar

EPS, H_BETA, C1_BETA, A_L, EPS_L = 0.1, 0.9, 15.0, 3.0, 0.1

for d in (2 * np.sin(np.pi / 10) * 5, 2 * np.sin(np.pi / 12) * 5):
    for ratio in (0.6, 1.0):
        d_prime = ratio * d
        x = np.linspace(1e-4, d_prime, 20001)
        z = sigma_norm_scalar(x, EPS)
        force = C1_BETA * np.abs(phi_beta(z, sigma_norm_scalar(d_prime, EPS), H_BETA)) * x / np.sqrt(1 + EPS * x * x)
        print(f"d = {d:.4f}, d' = {ratio} d = {d_prime:.3f}: peak beta force {force.max():.1f} at clearance {x[force.argmax()]:.2f}; "
              f"{force[np.searchsorted(x, 0.1)]:.1f} at clearance 0.1")
for c1_gamma in (4.3, 4.9, 5.2):
    print(f"c1_gamma = {c1_gamma}: gamma gradient force tends to c1_gamma * a_L / sqrt(eps_L) = {c1_gamma * A_L / np.sqrt(EPS_L):.1f} far from the leader")
