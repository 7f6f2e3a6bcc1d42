//! A fixed-capacity polyline buffer, so decoding a candidate allocates nothing.

use super::geometry::Point;

/// Most free waypoints a scenario may have.
pub const MAX_WAYPOINTS: usize = 64;
/// Start + waypoints + goal.
pub const MAX_POINTS: usize = MAX_WAYPOINTS + 2;

/// start → waypoints → goal, stored inline (≈1.6 KB on the stack).
#[derive(Clone, Copy, Debug)]
pub struct PathBuf {
    points: [Point; MAX_POINTS],
    len: usize,
}

impl Default for PathBuf {
    fn default() -> Self {
        Self {
            points: [Point::origin(); MAX_POINTS],
            len: 0,
        }
    }
}

impl PathBuf {
    pub fn clear(&mut self) {
        self.len = 0;
    }

    /// Appends a point; points beyond the capacity are ignored (scenarios
    /// are validated to at most [`MAX_WAYPOINTS`], so this cannot happen).
    pub fn push(&mut self, p: Point) {
        if self.len < MAX_POINTS {
            self.points[self.len] = p;
            self.len += 1;
        }
    }

    pub fn as_slice(&self) -> &[Point] {
        &self.points[..self.len]
    }

    pub fn from_points(points: &[Point]) -> Self {
        let mut path = Self::default();
        for p in points {
            path.push(*p);
        }
        path
    }
}
