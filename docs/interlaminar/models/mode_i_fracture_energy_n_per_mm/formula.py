import numpy as np


def mode_i_fracture_energy_n_per_mm(sb_kratio, beta, sb_ref_str_mpa):
    """gepdem GEP model; arguments may be numpy arrays."""
    return 0.8936192794205392 * np.tanh(np.power(10.0, np.arctan(beta)**2))**4 + 0.8936192794205392 * np.power(10.0, np.log10(beta) + np.sqrt(sb_ref_str_mpa) - beta) + 0.8936192794205392 * np.exp(np.tanh(2.0 * (beta**2 * (np.sqrt(sb_ref_str_mpa) - beta)))) + 0.8936192794205392 * np.tanh(np.arctan(beta**16)) - 2.0609102000882755
