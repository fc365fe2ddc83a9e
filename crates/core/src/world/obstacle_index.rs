//! A uniform grid over a map's obstacles: which obstacles may touch a box (a broad phase).
//!
//! Every question [`Map`](super::map::Map) answers about obstacles near a point (is a disc free,
//! where does a swept disc stop, what does a range ray read) only involves obstacles near that
//! point. The grid buckets each obstacle's bounding box into square cells so that a query
//! visits the cells a box overlaps instead of every obstacle: the cost of a query depends on
//! the obstacle density, not on the map's size or obstacle count.
//!
//! Invariants: [`ObstacleGrid::candidates`] returns, in ascending index order and without
//! repeats, every obstacle whose bounding box overlaps the queried box (and possibly a few
//! more from the same cells), so a caller that tests candidates in that order gets exactly
//! what testing every obstacle in index order gives — bit for bit, ties included.
//! [`ObstacleGrid::candidates_unordered`] and [`ObstacleGrid::all_candidates`] give the same
//! set in the order the cells are visited, for callers whose answer does not depend on the
//! order (an `all` of a pure test, a minimum). Small maps (at most [`BRUTE_FORCE_MAX`]
//! obstacles) are not bucketed: every obstacle is a candidate.
//!
//! Repeats are avoided without sorting: an obstacle whose box spans several cells is listed
//! in each of them, and a query reports it only from its *reference cell*, the lowest column
//! and row that both the query's span and the obstacle's own span contain (one cell per
//! obstacle and query, so neither a sort nor a per-query mark is needed).

use glam::Vec2;

use super::map::Obstacle;

/// Up to this many obstacles a query just lists them all (the grid would cost more).
pub const BRUTE_FORCE_MAX: usize = 16;

/// Cells are squares of this side at least, metres (about an obstacle's and a ray's size).
const MIN_CELL: f32 = 2.0;

/// Obstacle indices bucketed by grid cell (compressed rows: `ids[starts[c]..starts[c + 1]]`).
#[derive(Debug, Clone, PartialEq)]
pub struct ObstacleGrid {
    cell: f32,
    nx: usize,
    ny: usize,
    /// `None`: few obstacles, every one is a candidate.
    buckets: Option<(Vec<u32>, Vec<u32>)>,
    /// Each obstacle's own span of cells `[i0, i1, j0, j1]` (empty without buckets).
    spans: Vec<[u32; 4]>,
    count: usize,
}

impl ObstacleGrid {
    /// The grid of `obstacles` in a `width` × `height` world.
    pub fn new(width: f32, height: f32, obstacles: &[Obstacle]) -> ObstacleGrid {
        let count = obstacles.len();
        if count <= BRUTE_FORCE_MAX {
            return ObstacleGrid {
                cell: 1.0,
                nx: 0,
                ny: 0,
                buckets: None,
                spans: Vec::new(),
                count,
            };
        }
        let largest = obstacles
            .iter()
            .map(|o| 2.0 * o.half_size().max_element())
            .fold(0.0f32, f32::max);
        let cell = largest.max(MIN_CELL);
        let nx = ((width / cell).ceil() as usize).max(1);
        let ny = ((height / cell).ceil() as usize).max(1);
        let mut per_cell: Vec<Vec<u32>> = vec![Vec::new(); nx * ny];
        let grid = ObstacleGrid {
            cell,
            nx,
            ny,
            buckets: None,
            spans: Vec::new(),
            count,
        };
        let mut spans = Vec::with_capacity(count);
        for (k, o) in obstacles.iter().enumerate() {
            let h = o.half_size();
            let (lo, hi) = (o.center - h, o.center + h);
            spans.push(grid.span(lo, hi).map(|v| v as u32));
            grid.for_cells(lo, hi, |c| per_cell[c].push(k as u32));
        }
        let mut starts = Vec::with_capacity(nx * ny + 1);
        let mut ids = Vec::new();
        starts.push(0);
        for bucket in &per_cell {
            ids.extend_from_slice(bucket);
            starts.push(ids.len() as u32);
        }
        ObstacleGrid {
            buckets: Some((starts, ids)),
            spans,
            ..grid
        }
    }

    /// The number of obstacles the grid was built for.
    pub fn len(&self) -> usize {
        self.count
    }

    /// Whether it was built for no obstacles.
    pub fn is_empty(&self) -> bool {
        self.count == 0
    }

    /// The rectangle of cells the box `[lo, hi]` overlaps, `[i0, i1, j0, j1]` inclusive
    /// (clamped to the grid; a box outside the world still gets the border cells it is
    /// closest to; a non-finite box every cell). `None` for a grid that buckets nothing
    /// (at most [`BRUTE_FORCE_MAX`] obstacles: every one is a candidate of every box).
    ///
    /// An obstacle is a candidate of a box exactly when the span of the box and the span of
    /// the obstacle's bounding box share a cell.
    pub fn cell_span(&self, lo: Vec2, hi: Vec2) -> Option<[usize; 4]> {
        self.buckets.as_ref().map(|_| self.span(lo, hi))
    }

    /// The columns `[i0, i1]` and rows `[j0, j1]` of [`ObstacleGrid::cell_span`] for the
    /// finite box `[lo, hi]`, one axis at a time: `axis_span(lo.x, hi.x, 0)` and
    /// `axis_span(lo.y, hi.y, 1)` are the span's two halves. `None` as for `cell_span`.
    pub fn axis_span(&self, lo: f32, hi: f32, axis: usize) -> Option<[usize; 2]> {
        self.buckets.as_ref()?;
        let n = if axis == 0 { self.nx } else { self.ny };
        Some([cell_index(lo, self.cell, n), cell_index(hi, self.cell, n)])
    }

    fn span(&self, lo: Vec2, hi: Vec2) -> [usize; 4] {
        if !(lo.is_finite() && hi.is_finite()) {
            return [0, self.nx - 1, 0, self.ny - 1];
        }
        [
            cell_index(lo.x, self.cell, self.nx),
            cell_index(hi.x, self.cell, self.nx),
            cell_index(lo.y, self.cell, self.ny),
            cell_index(hi.y, self.cell, self.ny),
        ]
    }

    /// Calls `f` with the index of every cell of the box's span (see
    /// [`ObstacleGrid::cell_span`]).
    fn for_cells(&self, lo: Vec2, hi: Vec2, mut f: impl FnMut(usize)) {
        let [i0, i1, j0, j1] = self.span(lo, hi);
        for j in j0..=j1 {
            for i in i0..=i1 {
                f(j * self.nx + i);
            }
        }
    }

    /// The obstacles whose bounding box may overlap `[lo, hi]`, ascending, without repeats,
    /// into `out` (cleared first).
    pub fn candidates(&self, lo: Vec2, hi: Vec2, out: &mut Vec<u32>) {
        let cells = self.candidates_unordered(lo, hi, out);
        // One cell's bucket is already ascending (filled in index order).
        if cells > 1 {
            out.sort_unstable();
        }
    }

    /// The set of [`ObstacleGrid::candidates`], without repeats, in the order the cells are
    /// visited, into `out` (cleared first); returns the number of cells visited (0 for a
    /// grid that buckets nothing, which lists every obstacle in index order).
    pub fn candidates_unordered(&self, lo: Vec2, hi: Vec2, out: &mut Vec<u32>) -> usize {
        out.clear();
        let mut cells = 0;
        self.all_candidates(
            lo,
            hi,
            |k| {
                out.push(k);
                true
            },
            &mut cells,
        );
        cells
    }

    /// Calls `f` with each candidate of `[lo, hi]` (the set of [`ObstacleGrid::candidates`],
    /// in the order of [`ObstacleGrid::candidates_unordered`]) until it returns false;
    /// returns whether it never did. `cells` is set to the number of cells visited.
    pub fn all_candidates(
        &self,
        lo: Vec2,
        hi: Vec2,
        mut f: impl FnMut(u32) -> bool,
        cells: &mut usize,
    ) -> bool {
        *cells = 0;
        let Some((starts, ids)) = &self.buckets else {
            return (0..self.count as u32).all(f);
        };
        let [i0, i1, j0, j1] = self.span(lo, hi);
        *cells = (i1 - i0 + 1) * (j1 - j0 + 1);
        for j in j0..=j1 {
            for i in i0..=i1 {
                let c = j * self.nx + i;
                for &k in &ids[starts[c] as usize..starts[c + 1] as usize] {
                    // Only from the reference cell (see the module doc): the first column
                    // and row both spans share.
                    let [a0, _, b0, _] = self.spans[k as usize];
                    if i == i0.max(a0 as usize) && j == j0.max(b0 as usize) && !f(k) {
                        return false;
                    }
                }
            }
        }
        true
    }
}

/// The cell of coordinate `v` among `n` cells of side `cell`: `⌊v / cell⌋` clamped to
/// `0..n` (NaN: 0). The float-to-integer cast truncates toward zero and saturates (negative
/// and NaN to 0, too large to the maximum), which for every `v` is the clamp of the floor:
/// the floor differs from the truncation only below 0, where both clamp to 0. No call to
/// `floorf`, which the baseline x86-64 target has no instruction for.
#[inline]
fn cell_index(v: f32, cell: f32, n: usize) -> usize {
    ((v / cell) as usize).min(n - 1)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::world::map::ObstacleShape;

    fn disc(x: f32, y: f32, r: f32) -> Obstacle {
        Obstacle {
            center: Vec2::new(x, y),
            shape: ObstacleShape::Disc { radius: r },
        }
    }

    fn overlaps(o: &Obstacle, lo: Vec2, hi: Vec2) -> bool {
        let h = o.half_size();
        let (a, b) = (o.center - h, o.center + h);
        a.x <= hi.x && b.x >= lo.x && a.y <= hi.y && b.y >= lo.y
    }

    #[test]
    fn candidates_hold_every_overlapping_obstacle_in_index_order() {
        let obstacles: Vec<Obstacle> = (0..200)
            .map(|k| {
                let f = k as f32;
                disc(
                    (f * 7.3) % 60.0,
                    (f * 3.1) % 40.0,
                    0.3 + (k % 5) as f32 * 0.2,
                )
            })
            .collect();
        let grid = ObstacleGrid::new(60.0, 40.0, &obstacles);
        assert!(grid.buckets.is_some());
        let mut out = Vec::new();
        for q in 0..300 {
            let f = q as f32;
            let lo = Vec2::new((f * 1.7) % 62.0 - 1.0, (f * 2.9) % 42.0 - 1.0);
            let hi = lo + Vec2::new(1.0 + (q % 7) as f32, 0.5 + (q % 3) as f32);
            grid.candidates(lo, hi, &mut out);
            assert!(out.windows(2).all(|w| w[0] < w[1]), "{out:?}");
            // Exactly the obstacles of the cells the box spans, each once.
            let (starts, ids) = grid.buckets.as_ref().expect("bucketed");
            let mut union = Vec::new();
            grid.for_cells(lo, hi, |c| {
                union.extend_from_slice(&ids[starts[c] as usize..starts[c + 1] as usize])
            });
            union.sort_unstable();
            union.dedup();
            assert_eq!(out, union, "{lo} {hi}");
            let mut unordered = Vec::new();
            grid.candidates_unordered(lo, hi, &mut unordered);
            assert_eq!(unordered.len(), union.len(), "no repeats: {unordered:?}");
            unordered.sort_unstable();
            assert_eq!(unordered, union);
            for (k, o) in obstacles.iter().enumerate() {
                if overlaps(o, lo, hi) {
                    assert!(
                        out.contains(&(k as u32)),
                        "obstacle {k} missing for {lo} {hi}"
                    );
                }
            }
        }
    }

    #[test]
    fn cell_index_is_the_clamped_floor() {
        let cell = 2.3f32;
        let mut values = vec![
            f32::NAN,
            f32::INFINITY,
            f32::NEG_INFINITY,
            -0.0,
            0.0,
            -1e-30,
            f32::MIN_POSITIVE,
            1e30,
            -1e30,
        ];
        for k in -400..400 {
            let v = k as f32 * 0.173;
            values.extend([v, v.next_up(), v.next_down(), k as f32 * cell]);
        }
        for n in [1, 7, 50] {
            for &v in &values {
                let floor = ((v / cell).floor().max(0.0) as usize).min(n - 1);
                assert_eq!(cell_index(v, cell, n), floor, "{v} of {n} cells");
            }
        }
    }

    #[test]
    fn a_small_map_lists_every_obstacle() {
        let obstacles = vec![disc(1.0, 1.0, 0.5), disc(9.0, 9.0, 0.5)];
        let grid = ObstacleGrid::new(10.0, 10.0, &obstacles);
        let mut out = Vec::new();
        grid.candidates(Vec2::ZERO, Vec2::ONE, &mut out);
        assert_eq!(out, [0, 1]);
    }

    #[test]
    fn a_non_finite_box_visits_every_cell() {
        let obstacles: Vec<Obstacle> = (0..40).map(|k| disc(k as f32, 5.0, 0.4)).collect();
        let grid = ObstacleGrid::new(40.0, 10.0, &obstacles);
        let mut out = Vec::new();
        grid.candidates(Vec2::splat(f32::NAN), Vec2::splat(f32::NAN), &mut out);
        assert_eq!(out.len(), 40);
    }
}
