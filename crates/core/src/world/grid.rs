//! An occupancy grid over the map: which cells a robot's centre may occupy, their connected
//! regions, and shortest grid paths (A*).
//!
//! Used to reject random maps that wall a region off, to draw start positions from the one
//! connected free region, and to measure shortest collision-free path lengths.

use super::map::Map;
use glam::Vec2;
use std::cmp::Reverse;
use std::collections::BinaryHeap;

/// A grid of square cells; a cell is free when a disc of `radius` fits at its centre.
#[derive(Debug, Clone)]
pub struct FreeGrid {
    pub cell: f32,
    pub nx: usize,
    pub ny: usize,
    free: Vec<bool>,
}

impl FreeGrid {
    /// Rasterise `map` for discs of `radius` at cells of side `cell`.
    pub fn new(map: &Map, radius: f32, cell: f32) -> FreeGrid {
        let nx = (map.width / cell).floor().max(1.0) as usize;
        let ny = (map.height / cell).floor().max(1.0) as usize;
        // Cell (i, j) is free exactly when `map.is_free(centre, radius, 0.0)`.
        let free = map.free_cells(radius, cell, nx, ny);
        FreeGrid { cell, nx, ny, free }
    }

    /// The centre of cell `(i, j)`.
    pub fn center(&self, i: usize, j: usize) -> Vec2 {
        Vec2::new((i as f32 + 0.5) * self.cell, (j as f32 + 0.5) * self.cell)
    }

    /// The cell containing `p`, if inside the grid.
    pub fn cell_of(&self, p: Vec2) -> Option<(usize, usize)> {
        if !p.is_finite() || p.x < 0.0 || p.y < 0.0 {
            return None;
        }
        let (i, j) = ((p.x / self.cell) as usize, (p.y / self.cell) as usize);
        (i < self.nx && j < self.ny).then_some((i, j))
    }

    /// Whether cell `(i, j)` is free.
    pub fn is_free(&self, i: usize, j: usize) -> bool {
        self.free[j * self.nx + i]
    }

    /// Label the 4-connected free regions; returns (label per cell, region count).
    /// Blocked cells get `u32::MAX`. Regions are numbered in the order of their first cell
    /// (row-major).
    pub fn regions(&self) -> (Vec<u32>, u32) {
        let (nx, ny) = (self.nx, self.ny);
        let mut label = vec![u32::MAX; self.free.len()];
        let mut count = 0;
        let mut stack: Vec<u32> = Vec::new();
        for start in 0..self.free.len() {
            if !self.free[start] || label[start] != u32::MAX {
                continue;
            }
            label[start] = count;
            stack.push(start as u32);
            while let Some(k) = stack.pop() {
                let k = k as usize;
                let (i, j) = (k % nx, k / nx);
                let mut visit = |n: usize| {
                    if self.free[n] && label[n] == u32::MAX {
                        label[n] = count;
                        stack.push(n as u32);
                    }
                };
                if i + 1 < nx {
                    visit(k + 1);
                }
                if i > 0 {
                    visit(k - 1);
                }
                if j + 1 < ny {
                    visit(k + nx);
                }
                if j > 0 {
                    visit(k - nx);
                }
            }
            count += 1;
        }
        (label, count)
    }

    /// Number of free cells.
    pub fn free_count(&self) -> usize {
        self.free.iter().filter(|f| **f).count()
    }

    /// Length of the shortest 8-connected grid path between the cells of `a` and `b`
    /// (diagonals only where both side cells are free), or `None` when unreachable.
    pub fn shortest_path_length(&self, a: Vec2, b: Vec2) -> Option<f32> {
        let (ai, aj) = self.cell_of(a)?;
        let (bi, bj) = self.cell_of(b)?;
        let (start, goal) = (aj * self.nx + ai, bj * self.nx + bi);
        if !self.free[start] || !self.free[goal] {
            return None;
        }
        // Integer costs (10 straight, 14 diagonal) keep the heap ordering exact.
        let h = |k: usize| {
            let (i, j) = ((k % self.nx) as i64, (k / self.nx) as i64);
            let (dx, dy) = ((i - bi as i64).abs(), (j - bj as i64).abs());
            (10 * dx.max(dy) + 4 * dx.min(dy)) as u64
        };
        let mut dist = vec![u64::MAX; self.free.len()];
        let mut heap = BinaryHeap::new();
        dist[start] = 0;
        heap.push(Reverse((h(start), start)));
        while let Some(Reverse((_, k))) = heap.pop() {
            if k == goal {
                let grid = dist[k] as f32 / 10.0 * self.cell;
                return Some(grid.max((b - a).length()));
            }
            let (i, j) = ((k % self.nx) as isize, (k / self.nx) as isize);
            for (di, dj) in [
                (1, 0),
                (-1, 0),
                (0, 1),
                (0, -1),
                (1, 1),
                (1, -1),
                (-1, 1),
                (-1, -1),
            ] {
                let (x, y) = (i + di, j + dj);
                if x < 0 || y < 0 || x as usize >= self.nx || y as usize >= self.ny {
                    continue;
                }
                let n = y as usize * self.nx + x as usize;
                if !self.free[n] {
                    continue;
                }
                let diagonal = di != 0 && dj != 0;
                if diagonal
                    && (!self.free[j as usize * self.nx + x as usize]
                        || !self.free[y as usize * self.nx + i as usize])
                {
                    continue;
                }
                let nd = dist[k] + if diagonal { 14 } else { 10 };
                if nd < dist[n] {
                    dist[n] = nd;
                    heap.push(Reverse((nd + h(n), n)));
                }
            }
        }
        None
    }
}
