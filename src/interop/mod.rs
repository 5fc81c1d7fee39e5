//! Other tools' formats: the model as an OpenSim model ([`osim`]), and
//! readers of OpenSim's own files ([`opensim`]).

pub mod opensim;
pub mod osim;
