//! gepdem: calibration of discrete element models of ductile adhesive joints
//! with gene expression programming.
//!
//! * [`scene`]: specimens as plain data no engine owns;
//! * [`engine`]: the narrow engine interface and the engine registry;
//! * [`virtual_tests`]: virtual experiments, one file each, registered by name;
//! * [`reduction`]: the properties read off a test's curve, virtual or lab, by one function per test;
//! * [`joint_theory`]: the analytic joint theories the virtual tests are checked against;
//! * [`config`]: the parameter file and its checks;
//! * [`output`]: JSON, CSV, SVG and VTK writers (the only module that does I/O besides the CLI).

pub mod adherend;
pub mod calibration;
pub mod campaign;
pub mod code_revision;
pub mod config;
pub mod crosscheck;
pub mod dataset;
pub mod diagnosis;
pub mod effects;
pub mod engine;
pub mod experiments;
pub mod gep;
pub mod joint_theory;
pub mod models;
pub mod output;
pub mod paper;
pub mod reduction;
pub mod reproduce;
pub mod runs;
pub mod sampling;
pub mod scene;
pub mod sensitivity;
pub mod specimen;
pub mod study;
pub mod timestep;
pub mod virtual_tests;
