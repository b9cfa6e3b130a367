//! The linear system on free cells: 4 x_c − Σ_{free face neighbours} x_n = b_c.
//!
//! Vectors are full-grid (`nx·ny`) with zeros on non-free cells, so every solver shares
//! one indexing. Non-free neighbours are Dirichlet data and live in `b`.

/// A masked 5-point Laplace system on an `nx`×`ny` block of cells.
#[derive(Clone, Debug)]
pub(crate) struct Problem {
    pub nx: usize,
    pub ny: usize,
    pub free: Vec<bool>,
    pub b: Vec<f64>,
}

impl Problem {
    pub fn len(&self) -> usize {
        self.nx * self.ny
    }

    /// Calls `f(c, (A x)_c)` for every cell in index order ((A x)_c = 0 off free cells);
    /// one streaming pass over `x`.
    #[inline(always)]
    fn for_each_ax(&self, x: &[f64], mut f: impl FnMut(usize, f64)) {
        let (nx, ny) = (self.nx, self.ny);
        let zeros = vec![0.0; nx];
        for j in 0..ny {
            let row = &x[j * nx..(j + 1) * nx];
            let dn: &[f64] = if j > 0 {
                &x[(j - 1) * nx..j * nx]
            } else {
                &zeros
            };
            let up: &[f64] = if j + 1 < ny {
                &x[(j + 1) * nx..(j + 2) * nx]
            } else {
                &zeros
            };
            let frow = &self.free[j * nx..(j + 1) * nx];
            for i in 0..nx {
                let left = if i > 0 { row[i - 1] } else { 0.0 };
                let right = if i + 1 < nx { row[i + 1] } else { 0.0 };
                let v = 4.0 * row[i] - left - right - dn[i] - up[i];
                f(j * nx + i, if frow[i] { v } else { 0.0 });
            }
        }
    }

    /// `out = rhs − A x` on free cells (0 elsewhere), returning ‖out‖₂.
    pub fn residual_of(&self, rhs: &[f64], x: &[f64], out: &mut [f64]) -> f64 {
        let mut s = 0.0;
        self.for_each_ax(x, |c, v| {
            let r = if self.free[c] { rhs[c] - v } else { 0.0 };
            out[c] = r;
            s += r * r;
        });
        s.sqrt()
    }

    /// ‖b − A x‖₂ without storing the residual.
    pub fn residual_norm(&self, x: &[f64]) -> f64 {
        let mut s = 0.0;
        self.for_each_ax(x, |c, v| {
            if self.free[c] {
                let r = self.b[c] - v;
                s += r * r;
            }
        });
        s.sqrt()
    }

    /// `r = b − A x`, returning ‖r‖₂.
    pub fn residual(&self, x: &[f64], r: &mut [f64]) -> f64 {
        self.residual_of(&self.b, x, r)
    }

    pub fn b_norm(&self) -> f64 {
        self.b.iter().map(|v| v * v).sum::<f64>().sqrt()
    }
}

/// What a linear solve produced.
#[derive(Clone, Debug)]
pub(crate) struct LinearOutcome {
    pub x: Vec<f64>,
    pub iterations: usize,
    pub relative_residual: f64,
    /// The relative residual of the start the solve iterated from (1 from zero).
    pub initial_residual: f64,
}

/// A solver of [`Problem`]s to a relative residual `tol`.
pub(crate) trait LinearSolve {
    fn name(&self) -> &'static str;
    fn solve_linear(
        &self,
        p: &Problem,
        x0: Option<&[f64]>,
        tol: f64,
        max_iterations: usize,
        top: bool,
    ) -> Result<LinearOutcome, super::SolveError>;
}
