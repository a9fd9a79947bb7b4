import numpy as np


def mode_ii_fracture_energy_n_per_mm(sb_kratio, beta, sb_ref_str_mpa):
    """gepdem GEP model; arguments may be numpy arrays."""
    return 0.7017904408281384 * np.exp(sb_ref_str_mpa - beta) - 0.7017904408281384 / beta - 0.7017904408281384 * beta + 0.7017904408281384 * np.arctan(sb_ref_str_mpa) + 1.3924493331991048
