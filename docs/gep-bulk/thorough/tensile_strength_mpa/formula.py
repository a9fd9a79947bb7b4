import numpy as np


def tensile_strength_mpa(sb_emod_mpa, sb_kratio, sb_rmul, sb_ref_str_mpa, rmin_mm, alpha_a, beta):
    """gepdem GEP model; arguments may be numpy arrays."""
    return 0.5283171245044634 * np.tanh(sb_ref_str_mpa * np.log10(alpha_a)) + 0.5283171245044634 * np.tanh((-0.022871888134515007) * np.log10(sb_emod_mpa)) + 0.5283171245044634 * (sb_ref_str_mpa * np.exp(np.log(rmin_mm) * (sb_ref_str_mpa + sb_kratio)) * sb_rmul) + 0.5283171245044634 * (sb_rmul * sb_ref_str_mpa) - 0.13563674344696164
