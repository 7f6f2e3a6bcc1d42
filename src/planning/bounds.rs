//! The ranges a scenario's numbers must keep: wide enough for any real
//! flight, narrow enough that no cost, measure or picture overflows to
//! infinity (the widest path the bounds allow still costs a finite number).

/// |altitude| of the band, the ends, a tower's top and a sphere's centre (m).
pub const MAX_ALTITUDE: f64 = 100_000.0;
/// |x|, |y| of an obstacle's centre (m, as for terrain coordinates).
pub const MAX_COORDINATE: f64 = 1e8;
/// An obstacle's radius (m).
pub const MAX_RADIUS: f64 = 1e6;
/// The least terrain clearance (m).
pub const MAX_CLEARANCE: f64 = 10_000.0;
/// The vehicle's speeds (m/s).
pub const MAX_SPEED: f64 = 1_000.0;
/// |acceleration| along the path (m/s²).
pub const MAX_ACCELERATION: f64 = 1_000.0;
/// Each objective weight.
pub const MAX_WEIGHT: f64 = 1e6;
/// λ of the static penalty.
pub const MAX_PENALTY_WEIGHT: f64 = 1e12;
