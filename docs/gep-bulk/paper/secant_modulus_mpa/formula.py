import numpy as np


def secant_modulus_mpa(sb_emod_mpa, sb_kratio, sb_rmul, sb_ref_str_mpa, rmin_mm, alpha_a, beta):
    """gepdem GEP model; arguments may be numpy arrays."""
    return np.log10(np.exp(2.0 * (sb_emod_mpa * sb_rmul) + sb_rmul)) + np.arctan(sb_emod_mpa / alpha_a) + np.arctan(np.arctan(beta**8) - sb_kratio * alpha_a + sb_rmul)
