import numpy as np


def tensile_strength_mpa(sb_emod_mpa, sb_kratio, sb_rmul, sb_ref_str_mpa, rmin_mm, alpha_a, beta):
    """gepdem GEP model; arguments may be numpy arrays."""
    return 0.17990051152782432 / np.power(10.0, sb_rmul) + 0.35980102305564865 * (sb_rmul * sb_ref_str_mpa) + 0.17990051152782432 * ((sb_rmul + np.log10(np.arctan(alpha_a**3))) * sb_ref_str_mpa) + 0.17990051152782432 * (sb_ref_str_mpa * np.log10(beta + np.arctan(sb_kratio))**2) - 0.11623689354073541
