import numpy as np


def peak_strain(sb_emod_mpa, sb_kratio, sb_rmul, sb_ref_str_mpa, rmin_mm, alpha_a, beta):
    """gepdem GEP model; arguments may be numpy arrays."""
    return 2.0 * rmin_mm + sb_ref_str_mpa * np.arctan(alpha_a)**4 / (sb_emod_mpa * np.sqrt(alpha_a))
