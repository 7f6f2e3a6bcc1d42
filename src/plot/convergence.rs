//! `convergence.svg`: best cost against iterations for one job, or the
//! mean curves of a study's algorithms; a log cost axis when the costs
//! span more than a decade (penalised early iterations dwarf the rest).

use super::axes::{self, Axes, Frame, Scale};
use super::colour;
use super::svg::{Anchor, Svg};
use super::PlotError;
use crate::planning::{PlanResult, StudyReport};

const WIDTH: f64 = 820.0;
const HEIGHT: f64 = 420.0;
const LEGEND_WIDTH: f64 = 150.0;

/// Most points a plan's curve is drawn with: more than two per pixel of
/// the 820-pixel-wide chart, so thinning does not change the line drawn.
pub const MAX_DRAWN_POINTS: usize = 2000;

/// One curve: a name and its (iteration, cost) points. Non-finite costs
/// (nothing feasible found yet) are left out.
#[derive(Clone, Debug, PartialEq)]
pub struct Curve {
    pub name: String,
    pub points: Vec<(f64, f64)>,
}

impl Curve {
    /// Costs after iteration 0, 1, 2, …
    pub fn from_costs(name: impl Into<String>, costs: &[f64]) -> Curve {
        Curve {
            name: name.into(),
            points: costs
                .iter()
                .enumerate()
                .map(|(i, &c)| (i as f64, c))
                .collect(),
        }
    }

    /// A plan's best cost after each recorded iteration, named by its
    /// algorithm; a long curve is thinned to [`MAX_DRAWN_POINTS`].
    pub fn of_plan(result: &PlanResult) -> Curve {
        Curve {
            name: result.algorithm.name().to_string(),
            points: result
                .convergence_evenly_spaced(MAX_DRAWN_POINTS)
                .iter()
                .map(|p| (p.iteration as f64, p.best_cost))
                .collect(),
        }
    }

    fn finite(&self) -> impl Iterator<Item = (f64, f64)> + '_ {
        self.points
            .iter()
            .copied()
            .filter(|(x, y)| x.is_finite() && y.is_finite())
    }
}

/// Share of the iterations whose (penalised, huge) costs may run off the
/// top of the chart, so that the rest of the run is readable.
const WARM_UP: f64 = 0.05;
/// How many times the post-warm-up maximum the warm-up must exceed to be cut.
const SPIKE: f64 = 3.0;

/// The cost axis: log when every cost is positive and they span more than
/// a factor of ten.
fn cost_scale(low: f64, high: f64) -> Scale {
    if low > 0.0 && high / low > 10.0 {
        Scale::Log {
            min: low * 0.9,
            max: high * 1.1,
        }
    } else {
        let pad = (high - low).abs() * 0.05;
        Scale::linear(low - pad, high + pad)
    }
}

/// The curves on one chart; `x_title` names the x unit.
pub fn convergence_svg(curves: &[Curve], title: &str, x_title: &str) -> Result<String, PlotError> {
    let mut x_max: f64 = 0.0;
    let mut low = f64::INFINITY;
    let mut peak = f64::NEG_INFINITY;
    for (x, y) in curves.iter().flat_map(Curve::finite) {
        x_max = x_max.max(x);
        low = low.min(y);
        peak = peak.max(y);
    }
    // The top of the axis: the highest cost after the warm-up.
    let mut high = curves
        .iter()
        .flat_map(Curve::finite)
        .filter(|(x, _)| *x >= x_max * WARM_UP)
        .map(|(_, y)| y)
        .fold(f64::NEG_INFINITY, f64::max);
    // Only a spike (penalised early costs) is cut off, not a steady descent.
    if !high.is_finite() || peak <= high * SPIKE {
        high = peak;
    }
    let clipped = peak > high;
    if !low.is_finite() {
        // Nothing finite to draw: an empty chart says so rather than failing.
        low = 0.0;
        high = 1.0;
    }
    let frame = Frame {
        left: 78.0,
        top: 40.0,
        width: WIDTH - 78.0 - LEGEND_WIDTH - 20.0,
        height: HEIGHT - 40.0 - 56.0,
    };
    let axes = Axes {
        frame,
        x: Scale::linear(0.0, x_max),
        y: cost_scale(low, high),
    };
    let mut svg = Svg::new(WIDTH, HEIGHT, title);
    axes::title(&mut svg, WIDTH, title);
    let y_title = match axes.y {
        Scale::Log { .. } => "best cost (log scale)",
        Scale::Linear { .. } => "best cost",
    };
    axes.draw(&mut svg, x_title, y_title, true);
    svg.raw(&format!(
        "<defs><clipPath id=\"chart-area\"><rect x=\"{:.1}\" y=\"{:.1}\" width=\"{:.1}\" height=\"{:.1}\"/></clipPath></defs>",
        frame.left, frame.top, frame.width, frame.height
    ));
    svg.group("id=\"curves\" clip-path=\"url(#chart-area)\"");
    for (i, curve) in curves.iter().enumerate() {
        let points: Vec<(f64, f64)> = curve.finite().map(|(x, y)| axes.point(x, y)).collect();
        svg.polyline(
            &points,
            &format!(
                "class=\"curve\" data-name=\"{}\" stroke=\"{}\" stroke-width=\"2\" stroke-linejoin=\"round\"",
                super::svg::escape(&curve.name),
                colour::series(i)
            ),
        );
    }
    svg.end_group();
    let lx = frame.right() + 20.0;
    for (i, curve) in curves.iter().enumerate() {
        let y = frame.top + 10.0 + 20.0 * i as f64;
        svg.line(
            lx,
            y - 4.0,
            lx + 22.0,
            y - 4.0,
            &format!("stroke=\"{}\" stroke-width=\"2.5\"", colour::series(i)),
        );
        svg.text(lx + 28.0, y, Anchor::Start, &curve.name, "");
    }
    if clipped {
        svg.text(
            frame.right(),
            frame.top - 6.0,
            Anchor::End,
            &format!("the first iterations' costs (up to {peak:.3e}) run off the top"),
            "fill=\"#666666\" font-size=\"11\"",
        );
    }
    if curves.iter().all(|c| c.finite().next().is_none()) {
        svg.text(
            frame.left + frame.width / 2.0,
            frame.top + frame.height / 2.0,
            Anchor::Middle,
            "no finite cost yet",
            "fill=\"#888888\"",
        );
    }
    Ok(svg.finish())
}

/// The mean curves of a study's algorithms, in table order.
pub fn study_svg(report: &StudyReport, title: &str) -> Result<String, PlotError> {
    let curves: Vec<Curve> = report
        .algorithms
        .iter()
        .map(|a| Curve::from_costs(a.algorithm.clone(), &a.mean_convergence))
        .collect();
    let x_title = match report.max_evaluations {
        Some(n) => format!("iteration (equal budget of {n} evaluations)"),
        None => "iteration".to_string(),
    };
    convergence_svg(&curves, title, &x_title)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn costs_spanning_decades_get_a_log_axis() {
        let s = cost_scale(5.0, 5e4);
        assert!(matches!(s, Scale::Log { .. }));
        // A little room beyond the extremes.
        assert!((s.min() - 4.5).abs() < 1e-9 && (s.max() - 5.5e4).abs() < 1e-6);
        assert!(matches!(cost_scale(500.0, 900.0), Scale::Linear { .. }));
        assert!(matches!(cost_scale(-1.0, 900.0), Scale::Linear { .. }));
    }

    #[test]
    fn non_finite_costs_are_left_out() {
        let c = Curve::from_costs("a", &[f64::INFINITY, 10.0, 5.0]);
        assert_eq!(c.finite().count(), 2);
        let doc = convergence_svg(&[c], "t", "iteration").unwrap();
        assert!(doc.contains("data-name=\"a\""));
    }

    #[test]
    fn warm_up_costs_run_off_the_top() {
        let mut costs = vec![1e6, 1e5];
        costs.extend((0..98).map(|i| 500.0 - i as f64));
        let doc = convergence_svg(&[Curve::from_costs("a", &costs)], "t", "iteration").unwrap();
        assert!(doc.contains("run off the top"));
        // Without the warm-up spike, nothing is clipped.
        let doc =
            convergence_svg(&[Curve::from_costs("a", &costs[2..])], "t", "iteration").unwrap();
        assert!(!doc.contains("run off the top"));
    }
}
