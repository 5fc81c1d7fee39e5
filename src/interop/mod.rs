//! Other tools' formats: the model as an OpenSim model ([`osim`]).

pub mod osim;
