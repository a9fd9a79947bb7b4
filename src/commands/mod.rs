//! The subcommands that are more than a few lines, one file each. Each reads
//! its inputs, calls the library, and writes its outputs: the library never
//! touches files on their behalf.

pub mod calibrate;
pub mod regress;
pub mod sensitivity;
pub mod study;
