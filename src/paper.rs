//! The numbers the paper publishes, in one place, so that every comparison
//! (report, studies, docs) quotes the same values with their source.

pub use crate::study::{FRACTURE_THICKNESSES_MM, PAPER_MODE_I, PAPER_SLJ_FLAT_UP_TO_MM, PAPER_SLJ_PEAK_LOAD_N};

/// §3.2, Fig. 6: the ranges the 300-sample bulk campaign covered in PFC.
pub const FIG6_TENSILE_STRENGTH_MPA: (f64, f64) = (0.3, 11.4);
pub const FIG6_PEAK_STRAIN: (f64, f64) = (0.1, 5.6);
pub const FIG6_SECANT_MODULUS_MPA: (f64, f64) = (0.4, 13.9);

/// §3.3, Fig. 7: most bulk SR models reach R² over 0.92.
pub const FIG7_MIN_R2: f64 = 0.92;

/// §4.2, Fig. 11: the largest fracture energies in the interlaminar data set (N/mm).
pub const FIG11_MAX_MODE_I_N_PER_MM: f64 = 9.72;
pub const FIG11_MAX_MODE_II_N_PER_MM: f64 = 31.5;

/// Table 4: the calibrated adjustable parameters (parameter-file keys and values).
pub const TABLE4: [(&str, &str, f64); 7] = [
    ("E_m (MPa)", "sb_emod_mpa", 1.0),
    ("K", "sb_kratio", 3.6),
    ("m", "sb_rmul", 1.8),
    ("f_r (MPa)", "sb_ref_str_mpa", 2.1),
    ("r_min (mm)", "rmin_mm", 0.1),
    ("α_a", "alpha_a", 1.33),
    ("β", "beta", 0.25),
];

/// Table 5, AL–AL: measured fracture energies (N/mm) and their scatter.
pub const TABLE5_AL_MODE_I_N_PER_MM: f64 = 2.11;
pub const TABLE5_AL_MODE_I_SD_N_PER_MM: f64 = 0.27;
pub const TABLE5_AL_MODE_II_N_PER_MM: f64 = 6.50;
pub const TABLE5_AL_MODE_II_SD_N_PER_MM: f64 = 0.20;
