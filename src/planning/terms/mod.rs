//! The cost terms: the paper's three costs, one type per file, and the
//! constraints turned into penalties.

mod altitude_change;
mod constraints;
mod length;
mod spso;
mod turning;

pub use altitude_change::{rms_altitude_change, AltitudeChange};
pub use constraints::{sampled_constraints, CLIMB_ANGLE, TURN_SPEED};
pub use length::{path_length, Length};
pub use spso::{SpsoAltitude, SpsoSmoothness, SpsoThreats};
pub use turning::{total_turning, Turning};
