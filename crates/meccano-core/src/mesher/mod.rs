//! Stages of the meccano pipeline that live between the engine modules: relocating inner nodes
//! once the boundary nodes have been mapped onto the surface.

pub mod relocate;
