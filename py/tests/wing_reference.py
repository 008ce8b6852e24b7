"""The wing's equations of motion in numpy, written independently from wing-model.md (used by
the tests and by benches/compare.py as the peers' plant)."""
import numpy as np


def wing_rhs(x, u, U, P):
    """The wing's equations of motion, written independently from wing-model.md."""
    h, al, hd, ad = x
    a, b = P["a"], P["b"]
    eff = al + hd / U + (0.5 - a) * b * ad / U
    L = P["rho"] * U**2 * b * P["c_l_alpha"] * eff + P["rho"] * U**2 * b * P["c_l_beta"] * u
    Mo = P["rho"] * U**2 * b**2 * P["c_m_alpha"] * eff + P["rho"] * U**2 * b**2 * P["c_m_beta"] * u
    sgn = lambda v: np.tanh(0.5 * P["sign_slope"] * v)
    ka = np.polyval(P["k_alpha"][::-1], al)
    rhs = np.array([-L - P["friction_h"] * sgn(hd) - P["c_h"] * hd - P["k_h"] * h,
                    Mo - P["friction_alpha"] * sgn(ad) - P["c_alpha"] * ad - ka * al])
    mxb = P["m_w"] * P["x_alpha"] * b
    Mm = np.array([[P["m_t"], mxb], [mxb, P["i_alpha"]]])
    acc = np.linalg.solve(Mm, rhs)
    return np.array([hd, ad, acc[0], acc[1]])
