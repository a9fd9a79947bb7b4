import numpy as np


def peak_strain(sb_emod_mpa, sb_kratio, sb_rmul, sb_ref_str_mpa, rmin_mm, alpha_a, beta):
    """gepdem GEP model; arguments may be numpy arrays."""
    return 0.42950579986674875 * (np.log10(sb_kratio) * alpha_a / sb_emod_mpa) + 0.42950579986674875 * (sb_ref_str_mpa * alpha_a / sb_emod_mpa) + 0.42950579986674875 * np.arctan(0.10207994239152265 * (np.power(10.0, alpha_a) * sb_ref_str_mpa / np.arctan(sb_ref_str_mpa))) + 0.42950579986674875 * np.arctan(sb_emod_mpa * np.sqrt(1 / np.tanh(alpha_a))) - 1.1208838916181918
