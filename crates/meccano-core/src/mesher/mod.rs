//! The meccano pipeline (paper, Section 2), one file per step, given a boundary map Pi
//! ([`crate::param::boundary_map`]): the approximation measure d(T) ([`approximation`]), the exact distance to the surface
//! ([`length_error`]), refinement to a
//! tolerance ([`adapt`]), the chord layer ([`chords`]), relocation of inner nodes
//! ([`relocate`]), the valid parametric mesh ([`parametric`]) and the wiring with stage timings ([`pipeline`]), and the
//! mesh that refines and coarsens in place afterwards ([`adaptive_mesh`], Pi kept as data in
//! [`surface_map`]).

pub mod adapt;
pub mod adaptive_mesh;
pub mod approximation;
pub mod chords;
pub mod coarse_start;
pub mod length_error;
pub mod parametric;
pub mod pipeline;
pub mod relocate;
pub mod surface_map;
