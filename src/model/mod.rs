//! The musculoskeletal model: linkage, passive joints, muscles, geometry and
//! energy. It knows nothing of grids, transcriptions or solvers.

pub mod energy;
pub mod equilibrium;
pub mod frames;
pub mod function;
pub mod geometry;
pub mod linkage;
pub mod muscle;
pub mod passive;
pub mod real;
pub mod system;

pub use system::{HessianEvaluator, Layout, Model, Muscle, NodeEval};
