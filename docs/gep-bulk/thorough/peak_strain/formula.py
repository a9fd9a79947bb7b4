import numpy as np


def peak_strain(sb_emod_mpa, sb_kratio, sb_rmul, sb_ref_str_mpa, rmin_mm, alpha_a, beta):
    """gepdem GEP model; arguments may be numpy arrays."""
    return 0.2596628944769483 * (np.arctan((rmin_mm + alpha_a)**4) * sb_ref_str_mpa / sb_emod_mpa) + 0.19253999487844997 * np.log10(sb_kratio)**2 + 0.19253999487844997 * (np.arctan(alpha_a**4) * (sb_ref_str_mpa / sb_emod_mpa + 1.176866887488703)) - 0.24233336876190448
