//! Discretisation: θ → cell (with the prior's mass per cell), continuous state → discrete index.

use crate::rng::Stream;
use crate::scenario::{Prior, StateGridSpec, ThetaSpec};
use serde::{Deserialize, Serialize};

/// Cells of θ: cell i is [edges[i], edges[i+1]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ThetaGrid {
    pub edges: Vec<f64>,
    /// b0's probability of each cell; sums to 1.
    pub mass: Vec<f64>,
}

impl ThetaGrid {
    /// The grid with `prior`'s mass in each cell. The scenario validated that it covers it.
    pub fn new(edges: &[f64], prior: &Prior) -> ThetaGrid {
        let cells = edges.len() - 1;
        let mut mass = vec![0.0; cells];
        match prior {
            Prior::Uniform { low, high } => {
                for (i, m) in mass.iter_mut().enumerate() {
                    let overlap = edges[i + 1].min(*high) - edges[i].max(*low);
                    *m = overlap.max(0.0) / (high - low);
                }
            }
            Prior::Points { points, weights } => {
                let total: f64 = weights.iter().sum();
                for (p, w) in points.iter().zip(weights) {
                    mass[cell_index(edges, *p)] += w / total;
                }
            }
        }
        ThetaGrid { edges: edges.to_vec(), mass }
    }

    /// The scenario's θ grid with b0's mass: built once per run and handed to every stage.
    pub fn of(theta: &ThetaSpec) -> ThetaGrid {
        ThetaGrid::new(&theta.grid.edges, &theta.prior)
    }

    pub fn cells(&self) -> usize {
        self.mass.len()
    }

    /// The cell holding θ (values beyond the edges go to the first or last cell).
    pub fn cell_of(&self, theta: f64) -> usize {
        cell_index(&self.edges, theta)
    }
}

fn cell_index(edges: &[f64], x: f64) -> usize {
    let cells = edges.len() - 1;
    edges[1..cells].partition_point(|e| *e <= x)
}

/// Draws θ from `prior`.
pub fn sample(prior: &Prior, rng: &mut Stream) -> f64 {
    match prior {
        Prior::Uniform { low, high } => rng.uniform_in(*low, *high),
        Prior::Points { points, weights } => points[rng.weighted(weights)],
    }
}

/// Draws θ from `prior` restricted to cell `cell` of `grid` (the cell must have mass).
pub fn sample_in_cell(prior: &Prior, grid: &ThetaGrid, cell: usize, rng: &mut Stream) -> f64 {
    let (lo, hi) = (grid.edges[cell], grid.edges[cell + 1]);
    match prior {
        Prior::Uniform { low, high } => rng.uniform_in(lo.max(*low), hi.min(*high)),
        Prior::Points { points, weights } => {
            let w: Vec<f64> = points.iter().zip(weights).map(|(p, w)| if cell_index(&grid.edges, *p) == cell { *w } else { 0.0 }).collect();
            points[rng.weighted(&w)]
        }
    }
}

/// A product grid over continuous state dimensions; each axis has inner edges, so an axis with
/// k edges has k + 1 bins. The flat index is row-major (the last axis varies fastest).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StateGrid {
    pub axes: Vec<Vec<f64>>,
    /// Axes whose bins reverse under the mirror map.
    pub mirrored: Vec<bool>,
}

impl StateGrid {
    pub fn new(spec: &StateGridSpec) -> StateGrid {
        StateGrid { axes: spec.axes.iter().map(|a| a.edges.clone()).collect(), mirrored: spec.axes.iter().map(|a| a.mirror).collect() }
    }

    /// The mirror image of a flat index: bin b of a mirrored axis with n bins becomes n − 1 − b.
    pub fn mirror(&self, flat: u32) -> u32 {
        let bins = self.decode(flat);
        let shape = self.shape();
        bins.iter().zip(&shape).zip(&self.mirrored).fold(0u32, |acc, ((b, n), m)| acc * n + if *m { n - 1 - b } else { *b })
    }

    /// Bins per axis.
    pub fn shape(&self) -> Vec<u32> {
        self.axes.iter().map(|e| e.len() as u32 + 1).collect()
    }

    /// Total number of discrete states.
    pub fn len(&self) -> u32 {
        self.shape().iter().product()
    }

    pub fn is_empty(&self) -> bool {
        self.axes.is_empty()
    }

    /// Flat index of a point (one value per axis).
    pub fn encode(&self, point: &[f64]) -> u32 {
        assert_eq!(point.len(), self.axes.len(), "one value per axis");
        self.axes
            .iter()
            .zip(point)
            .fold(0u32, |flat, (edges, x)| flat * (edges.len() as u32 + 1) + edges.partition_point(|e| *e <= *x) as u32)
    }

    /// Bin per axis of a flat index.
    pub fn decode(&self, mut flat: u32) -> Vec<u32> {
        let mut bins = vec![0; self.axes.len()];
        for (axis, edges) in self.axes.iter().enumerate().rev() {
            let n = edges.len() as u32 + 1;
            bins[axis] = flat % n;
            flat /= n;
        }
        bins
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uniform_mass_sums_to_one_and_respects_overlap() {
        let g = ThetaGrid::new(&[-2.0, -1.0, 0.0, 2.0], &Prior::Uniform { low: -2.0, high: 2.0 });
        assert_eq!(g.mass, vec![0.25, 0.25, 0.5]);
        assert_eq!((g.cell_of(-2.0), g.cell_of(-1.0), g.cell_of(1.99), g.cell_of(5.0)), (0, 1, 2, 2));
    }

    #[test]
    fn points_mass() {
        let g = ThetaGrid::new(&[-0.5, 0.5, 1.5], &Prior::Points { points: vec![0.0, 1.0], weights: vec![1.0, 3.0] });
        assert_eq!(g.mass, vec![0.25, 0.75]);
    }

    #[test]
    fn cell_samples_stay_in_their_cell() {
        let prior = Prior::Uniform { low: -2.0, high: 2.0 };
        let g = ThetaGrid::new(&[-3.0, -1.0, 0.5, 3.0], &prior);
        let mut rng = Stream::derive(0, "t", "t", 0);
        for cell in 0..3 {
            for _ in 0..100 {
                let t = sample_in_cell(&prior, &g, cell, &mut rng);
                assert_eq!(g.cell_of(t), cell);
                assert!((-2.0..2.0).contains(&t));
            }
        }
    }

    #[test]
    fn state_grid_encode_decode_round_trip() {
        let grid = StateGrid { axes: vec![vec![0.0, 1.0], vec![-1.0], vec![0.5, 1.5, 2.5]], mirrored: vec![true, false, true] };
        assert_eq!(grid.shape(), vec![3, 2, 4]);
        assert_eq!(grid.len(), 24);
        for flat in 0..grid.len() {
            let bins = grid.decode(flat);
            let point: Vec<f64> =
                bins.iter().zip(&grid.axes).map(|(b, edges)| if *b == 0 { edges[0] - 1.0 } else { edges[*b as usize - 1] }).collect();
            assert_eq!(grid.encode(&point), flat, "{bins:?}");
            assert_eq!(grid.mirror(grid.mirror(flat)), flat, "the mirror is an involution");
        }
        // (0, 1, 3) → (2, 1, 0).
        assert_eq!(grid.decode(grid.mirror(grid.encode(&[-9.0, 5.0, 9.0]))), vec![2, 1, 0]);
    }
}
