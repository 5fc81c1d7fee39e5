//! Ipopt's return status.

use std::fmt;

/// Ipopt's `ApplicationReturnStatus`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum SolveStatus {
    SolveSucceeded,
    SolvedToAcceptableLevel,
    InfeasibleProblemDetected,
    SearchDirectionBecomesTooSmall,
    DivergingIterates,
    UserRequestedStop,
    FeasiblePointFound,
    MaximumIterationsExceeded,
    RestorationFailed,
    ErrorInStepComputation,
    MaximumCpuTimeExceeded,
    NotEnoughDegreesOfFreedom,
    InvalidProblemDefinition,
    InvalidOption,
    InvalidNumberDetected,
    UnrecoverableException,
    NonIpoptExceptionThrown,
    InsufficientMemory,
    InternalError,
}

impl SolveStatus {
    const ALL: [SolveStatus; 19] = [
        SolveStatus::SolveSucceeded,
        SolveStatus::SolvedToAcceptableLevel,
        SolveStatus::InfeasibleProblemDetected,
        SolveStatus::SearchDirectionBecomesTooSmall,
        SolveStatus::DivergingIterates,
        SolveStatus::UserRequestedStop,
        SolveStatus::FeasiblePointFound,
        SolveStatus::MaximumIterationsExceeded,
        SolveStatus::RestorationFailed,
        SolveStatus::ErrorInStepComputation,
        SolveStatus::MaximumCpuTimeExceeded,
        SolveStatus::NotEnoughDegreesOfFreedom,
        SolveStatus::InvalidProblemDefinition,
        SolveStatus::InvalidOption,
        SolveStatus::InvalidNumberDetected,
        SolveStatus::UnrecoverableException,
        SolveStatus::NonIpoptExceptionThrown,
        SolveStatus::InsufficientMemory,
        SolveStatus::InternalError,
    ];

    /// Ipopt's numeric code (0 = Solve_Succeeded, -1 = Maximum_Iterations_Exceeded, ...).
    pub fn code(self) -> i32 {
        use SolveStatus::*;
        match self {
            SolveSucceeded => 0,
            SolvedToAcceptableLevel => 1,
            InfeasibleProblemDetected => 2,
            SearchDirectionBecomesTooSmall => 3,
            DivergingIterates => 4,
            UserRequestedStop => 5,
            FeasiblePointFound => 6,
            MaximumIterationsExceeded => -1,
            RestorationFailed => -2,
            ErrorInStepComputation => -3,
            MaximumCpuTimeExceeded => -4,
            NotEnoughDegreesOfFreedom => -10,
            InvalidProblemDefinition => -11,
            InvalidOption => -12,
            InvalidNumberDetected => -13,
            UnrecoverableException => -100,
            NonIpoptExceptionThrown => -101,
            InsufficientMemory => -102,
            InternalError => -199,
        }
    }

    /// Ipopt's name, e.g. `"Solve_Succeeded"`.
    pub fn name(self) -> &'static str {
        use SolveStatus::*;
        match self {
            SolveSucceeded => "Solve_Succeeded",
            SolvedToAcceptableLevel => "Solved_To_Acceptable_Level",
            InfeasibleProblemDetected => "Infeasible_Problem_Detected",
            SearchDirectionBecomesTooSmall => "Search_Direction_Becomes_Too_Small",
            DivergingIterates => "Diverging_Iterates",
            UserRequestedStop => "User_Requested_Stop",
            FeasiblePointFound => "Feasible_Point_Found",
            MaximumIterationsExceeded => "Maximum_Iterations_Exceeded",
            RestorationFailed => "Restoration_Failed",
            ErrorInStepComputation => "Error_In_Step_Computation",
            MaximumCpuTimeExceeded => "Maximum_CpuTime_Exceeded",
            NotEnoughDegreesOfFreedom => "Not_Enough_Degrees_Of_Freedom",
            InvalidProblemDefinition => "Invalid_Problem_Definition",
            InvalidOption => "Invalid_Option",
            InvalidNumberDetected => "Invalid_Number_Detected",
            UnrecoverableException => "Unrecoverable_Exception",
            NonIpoptExceptionThrown => "NonIpopt_Exception_Thrown",
            InsufficientMemory => "Insufficient_Memory",
            InternalError => "Internal_Error",
        }
    }

    /// The status with Ipopt code `code` (an unknown code maps to
    /// `InternalError`, as the C glue does).
    pub fn from_code(code: i32) -> SolveStatus {
        SolveStatus::ALL
            .into_iter()
            .find(|s| s.code() == code)
            .unwrap_or(SolveStatus::InternalError)
    }

    /// True for `Solve_Succeeded` and `Solved_To_Acceptable_Level`.
    pub fn is_success(self) -> bool {
        matches!(
            self,
            SolveStatus::SolveSucceeded | SolveStatus::SolvedToAcceptableLevel
        )
    }
}

impl fmt::Display for SolveStatus {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}
