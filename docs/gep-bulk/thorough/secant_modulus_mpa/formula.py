import numpy as np


def secant_modulus_mpa(sb_emod_mpa, sb_kratio, sb_rmul, sb_ref_str_mpa, rmin_mm, alpha_a, beta):
    """gepdem GEP model; arguments may be numpy arrays."""
    return 0.6353959853662658 * np.sqrt(sb_emod_mpa * sb_rmul / np.arctan(alpha_a)) + 0.05320218525485928 * (beta / sb_rmul) + 0.6353959853662658 * (sb_rmul * sb_emod_mpa / alpha_a) + 0.6353959853662658 * (sb_rmul * sb_emod_mpa / np.sqrt(sb_kratio)) - 0.6714561680288247
