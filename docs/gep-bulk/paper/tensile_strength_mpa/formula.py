import numpy as np


def tensile_strength_mpa(sb_emod_mpa, sb_kratio, sb_rmul, sb_ref_str_mpa, rmin_mm, alpha_a, beta):
    """gepdem GEP model; arguments may be numpy arrays."""
    return np.log(sb_rmul**2) + np.log(sb_ref_str_mpa**2) + np.log10(1 / (sb_rmul * sb_ref_str_mpa))**6
