//! A thin, reusable wrapper around a Clarabel QP.
//!
//! Every planner QP has the form
//!
//! ```text
//! minimise   ½ xᵀ P x + qᵀ x
//! subject to A_eq x  = b_eq          (Clarabel's zero cone)
//!            A_in x ≤ b_in           (Clarabel's nonnegative cone)
//! ```
//!
//! A [`QpBuilder`] collects P (upper triangle), q and the rows once; the
//! resulting [`Qp`] owns one `DefaultSolver` for the lifetime of the planner.
//! Each tick only the numbers change: `q` and `b` always, single entries of
//! `P` or `A` sometimes. Those go through Clarabel's `update_q`/`update_b`/
//! `update_P`/`update_A`, which keep the sparsity pattern and skip the setup
//! (there is no warm start in Clarabel). That is why presolve is disabled:
//! Clarabel refuses data updates on a presolved problem. Rows without a
//! bound are never written with a huge number; callers leave them out.
//!
//! A failed solve — infeasible, iteration limit, numerical trouble, or
//! non-finite data — is returned as a [`QpError`], never a panic.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSettingsBuilder, DefaultSolver, IPSolver, NonnegativeConeT,
    SolverStatus, ZeroConeT,
};
use serde::{Deserialize, Serialize};

/// Why a QP could not be set up or solved.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum QpError {
    /// Clarabel rejected the problem data or settings at setup.
    #[error("QP setup failed: {0}")]
    Setup(String),
    /// Clarabel refused a data update.
    #[error("QP data update failed: {0}")]
    Update(String),
    /// An entry of q, b, P or A was NaN or infinite; the solver was not run.
    #[error("QP data not finite: {what}[{index}] = {value}")]
    NonFinite {
        /// Which vector or matrix.
        what: &'static str,
        /// Index of the entry.
        index: usize,
        /// The offending value.
        value: f64,
    },
    /// A matrix entry outside the sparsity pattern fixed at build time.
    #[error("QP entry ({row}, {col}) is not in the sparsity pattern of {what}")]
    NotInPattern {
        /// `P` or `A`.
        what: &'static str,
        /// Row.
        row: usize,
        /// Column.
        col: usize,
    },
    /// The solver stopped without a (nearly) optimal solution.
    #[error("QP not solved: {0:?}")]
    Status(SolverStatus),
    /// The caller's data does not fit the problem (wrong lengths, limits
    /// that are not positive finite numbers).
    #[error("QP input: {0}")]
    Input(String),
}

impl QpError {
    /// A short name for reports (`PlanInfo::qp_failures`).
    pub fn short_name(&self) -> String {
        match self {
            QpError::Setup(_) => "SetupFailed".into(),
            QpError::Update(_) => "UpdateFailed".into(),
            QpError::NonFinite { .. } => "NonFiniteData".into(),
            QpError::NotInPattern { .. } => "NotInPattern".into(),
            QpError::Status(s) => format!("{s:?}"),
            QpError::Input(_) => "BadInput".into(),
        }
    }
}

/// Solver settings. [`SolverSettings::TUNED`] is what the planners use;
/// [`SolverSettings::CLARABEL_DEFAULT`] is Clarabel's defaults (with
/// presolve off, as data updates need) for accuracy comparisons.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SolverSettings {
    /// Absolute and relative duality-gap tolerance and feasibility
    /// tolerance (Clarabel's `tol_gap_abs`, `tol_gap_rel`, `tol_feas`).
    pub tol: f64,
    /// Iteration limit. No time limit is ever set: results must not depend
    /// on machine speed.
    pub max_iter: u32,
    /// Ruiz equilibration of the data at setup.
    pub equilibrate: bool,
    /// Iterative refinement of each KKT solve.
    pub iterative_refinement: bool,
}

impl SolverSettings {
    /// Tolerances 1e-6, at most 50 iterations, equilibration on, iterative
    /// refinement off. The accuracy this costs is measured in
    /// `tests/mpc_solver_tuning.rs` and reported by the benchmark.
    pub const TUNED: SolverSettings = SolverSettings {
        tol: 1e-6,
        max_iter: 50,
        equilibrate: true,
        iterative_refinement: false,
    };

    /// Clarabel's defaults: tolerances 1e-8, 200 iterations, equilibration
    /// and iterative refinement on.
    pub const CLARABEL_DEFAULT: SolverSettings = SolverSettings {
        tol: 1e-8,
        max_iter: 200,
        equilibrate: true,
        iterative_refinement: true,
    };

    /// The Clarabel settings: these values, presolve off, quiet.
    pub fn to_clarabel(&self) -> DefaultSettings<f64> {
        DefaultSettingsBuilder::default()
            .verbose(false)
            .presolve_enable(false)
            .input_sparse_dropzeros(false)
            .max_iter(self.max_iter)
            .tol_gap_abs(self.tol)
            .tol_gap_rel(self.tol)
            .tol_feas(self.tol)
            .equilibrate_enable(self.equilibrate)
            .iterative_refinement_enable(self.iterative_refinement)
            .build()
            .expect("every field has a valid value")
    }
}

/// `Ok` when every `(name, value)` is a positive finite number.
pub(crate) fn check_positive(values: &[(&str, f64)]) -> Result<(), QpError> {
    match values.iter().find(|(_, v)| !(v.is_finite() && *v > 0.0)) {
        Some((name, v)) => Err(QpError::Input(format!(
            "{name} = {v} must be a positive finite number"
        ))),
        None => Ok(()),
    }
}

impl Default for SolverSettings {
    fn default() -> Self {
        Self::TUNED
    }
}

/// A row of the constraint matrix, by block.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Row {
    /// Row `i` of the equality block `A_eq x = b_eq`.
    Eq(usize),
    /// Row `i` of the inequality block `A_in x ≤ b_in`.
    Ineq(usize),
}

/// Collects a QP's structure and initial numbers.
#[derive(Debug, Clone)]
pub struct QpBuilder {
    n: usize,
    p: Vec<(usize, usize, f64)>,
    q: Vec<f64>,
    eq: Vec<Vec<(usize, f64)>>,
    b_eq: Vec<f64>,
    ineq: Vec<Vec<(usize, f64)>>,
    b_ineq: Vec<f64>,
}

impl QpBuilder {
    /// A problem over `n` variables with P = 0, q = 0 and no rows.
    pub fn new(n: usize) -> Self {
        Self {
            n,
            p: Vec::new(),
            q: vec![0.0; n],
            eq: Vec::new(),
            b_eq: Vec::new(),
            ineq: Vec::new(),
            b_ineq: Vec::new(),
        }
    }

    /// Number of variables.
    pub fn n(&self) -> usize {
        self.n
    }

    /// Adds `w·xᵢ²` to the objective (P gets `2w` on the diagonal).
    pub fn add_square(&mut self, i: usize, w: f64) {
        self.p.push((i, i, 2.0 * w));
    }

    /// Adds `w·(xᵢ − r)²` to the objective, dropping the constant `w·r²`:
    /// `2w` on P's diagonal and `−2wr` in q.
    pub fn add_tracking(&mut self, i: usize, w: f64, r: f64) {
        self.p.push((i, i, 2.0 * w));
        self.q[i] += -2.0 * w * r;
    }

    /// Adds `v` to `P[i][j]` (and, implicitly, `P[j][i]`): the upper
    /// triangle is stored.
    pub fn add_p(&mut self, i: usize, j: usize, v: f64) {
        let (r, c) = if i <= j { (i, j) } else { (j, i) };
        self.p.push((r, c, v));
    }

    /// Adds `v` to `qᵢ`.
    pub fn add_q(&mut self, i: usize, v: f64) {
        self.q[i] += v;
    }

    /// Adds the equality row `Σ coef·x_col = b`.
    pub fn add_eq(&mut self, coefs: &[(usize, f64)], b: f64) -> Row {
        self.eq.push(coefs.to_vec());
        self.b_eq.push(b);
        Row::Eq(self.eq.len() - 1)
    }

    /// Adds the inequality row `Σ coef·x_col ≤ b`.
    pub fn add_le(&mut self, coefs: &[(usize, f64)], b: f64) -> Row {
        self.ineq.push(coefs.to_vec());
        self.b_ineq.push(b);
        Row::Ineq(self.ineq.len() - 1)
    }

    /// Sets up the Clarabel solver.
    pub fn build(self, settings: &SolverSettings) -> Result<Qp, QpError> {
        let n = self.n;
        let m_eq = self.eq.len();
        let m_in = self.ineq.len();
        let (mut pi, mut pj, mut pv) = (Vec::new(), Vec::new(), Vec::new());
        for &(i, j, v) in &self.p {
            pi.push(i);
            pj.push(j);
            pv.push(v);
        }
        // Every variable gets a diagonal entry, so P's pattern is fixed even
        // for variables that carry no quadratic cost.
        for i in 0..n {
            pi.push(i);
            pj.push(i);
            pv.push(0.0);
        }
        let p = CscMatrix::new_from_triplets(n, n, pi, pj, pv);
        let (mut ai, mut aj, mut av) = (Vec::new(), Vec::new(), Vec::new());
        for (r, row) in self.eq.iter().chain(self.ineq.iter()).enumerate() {
            for &(c, v) in row {
                ai.push(r);
                aj.push(c);
                av.push(v);
            }
        }
        let a = CscMatrix::new_from_triplets(m_eq + m_in, n, ai, aj, av);
        let mut b = self.b_eq.clone();
        b.extend_from_slice(&self.b_ineq);
        check_finite("q", &self.q)?;
        check_finite("b", &b)?;
        check_finite("P", &p.nzval)?;
        check_finite("A", &a.nzval)?;
        let cones = [ZeroConeT(m_eq), NonnegativeConeT(m_in)];
        let solver = DefaultSolver::new(&p, &self.q, &a, &b, &cones, settings.to_clarabel())
            .map_err(|e| QpError::Setup(e.to_string()))?;
        Ok(Qp {
            solver,
            n,
            m_eq,
            p_values: p.nzval.clone(),
            p,
            a_values: a.nzval.clone(),
            a,
            q: self.q,
            b,
            p_dirty: false,
            a_dirty: false,
            last: QpStats::default(),
        })
    }
}

fn check_finite(what: &'static str, v: &[f64]) -> Result<(), QpError> {
    match v.iter().position(|x| !x.is_finite()) {
        Some(index) => Err(QpError::NonFinite {
            what,
            index,
            value: v[index],
        }),
        None => Ok(()),
    }
}

/// QP instances keyed by a mask of optional row groups (see
/// [`crate::row_groups`]): each combination of groups is its own sparsity
/// pattern, hence its own solver, built on first use and then updated in
/// place every tick. The lateral and longitudinal QPs keep theirs here.
pub struct InstanceCache<I> {
    slots: Vec<Option<I>>,
}

impl<I> InstanceCache<I> {
    /// An empty cache for `groups` optional groups (masks `0..2^groups`).
    pub fn new(groups: u32) -> Self {
        Self {
            slots: (0..1usize << groups).map(|_| None).collect(),
        }
    }

    /// Whether the instance of `mask` is built.
    pub fn contains(&self, mask: usize) -> bool {
        self.slots.get(mask).is_some_and(Option::is_some)
    }

    /// Stores the instance of `mask`.
    ///
    /// # Panics
    /// If `mask` is not below `2^groups`.
    pub fn insert(&mut self, mask: usize, instance: I) -> &mut I {
        self.slots[mask].insert(instance)
    }

    /// The instance of `mask`, if built.
    pub fn get_mut(&mut self, mask: usize) -> Option<&mut I> {
        self.slots.get_mut(mask).and_then(Option::as_mut)
    }

    /// How many instances are built.
    pub fn built(&self) -> usize {
        self.slots.iter().filter(|s| s.is_some()).count()
    }
}

/// Figures of the last solve.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct QpStats {
    /// Clarabel's status (`Unsolved` before the first solve or when the
    /// data was rejected before solving).
    pub status: SolverStatus,
    /// Interior-point iterations.
    pub iterations: u32,
    /// Objective value `½xᵀPx + qᵀx` (without the constants dropped by
    /// [`QpBuilder::add_tracking`]).
    pub objective: f64,
    /// Wall time of the `solve()` call alone (s), measured around it (the
    /// solver's own `solve_time` also counts its one-off setup). Only
    /// benchmarks read this; it never enters a plan.
    pub solve_time: f64,
}

/// A QP with a persistent Clarabel solver.
pub struct Qp {
    solver: DefaultSolver<f64>,
    n: usize,
    m_eq: usize,
    p: CscMatrix<f64>,
    p_values: Vec<f64>,
    a: CscMatrix<f64>,
    a_values: Vec<f64>,
    q: Vec<f64>,
    b: Vec<f64>,
    p_dirty: bool,
    a_dirty: bool,
    last: QpStats,
}

impl std::fmt::Debug for Qp {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Qp")
            .field("n", &self.n)
            .field("rows", &self.b.len())
            .field("last", &self.last)
            .finish()
    }
}

impl Qp {
    /// Number of variables.
    pub fn n(&self) -> usize {
        self.n
    }

    /// Number of rows (equalities plus inequalities).
    pub fn rows(&self) -> usize {
        self.b.len()
    }

    /// The linear cost vector, to overwrite before [`Qp::solve`].
    pub fn q_mut(&mut self) -> &mut [f64] {
        &mut self.q
    }

    /// Sets the right-hand side of a row.
    pub fn set_b(&mut self, row: Row, value: f64) {
        let i = self.abs_row(row);
        self.b[i] = value;
    }

    /// The right-hand side of a row.
    pub fn b(&self, row: Row) -> f64 {
        self.b[self.abs_row(row)]
    }

    fn abs_row(&self, row: Row) -> usize {
        match row {
            Row::Eq(i) => i,
            Row::Ineq(i) => self.m_eq + i,
        }
    }

    /// Overwrites the coefficient of variable `col` in `row`; the entry must
    /// have been present at build time.
    pub fn set_a(&mut self, row: Row, col: usize, value: f64) -> Result<(), QpError> {
        let r = self.abs_row(row);
        let idx = find_entry(&self.a, r, col).ok_or(QpError::NotInPattern {
            what: "A",
            row: r,
            col,
        })?;
        if self.a_values[idx] != value {
            self.a_values[idx] = value;
            self.a_dirty = true;
        }
        Ok(())
    }

    /// Overwrites the (upper-triangle) entry `P[i][j]`; it must have been
    /// present at build time (every diagonal entry is).
    pub fn set_p(&mut self, i: usize, j: usize, value: f64) -> Result<(), QpError> {
        let (r, c) = if i <= j { (i, j) } else { (j, i) };
        let idx = find_entry(&self.p, r, c).ok_or(QpError::NotInPattern {
            what: "P",
            row: r,
            col: c,
        })?;
        if self.p_values[idx] != value {
            self.p_values[idx] = value;
            self.p_dirty = true;
        }
        Ok(())
    }

    /// Solves with the current data; returns the primal solution.
    ///
    /// Solved and AlmostSolved count as success; every other status, and
    /// non-finite data (checked before Clarabel sees it), is an error.
    pub fn solve(&mut self) -> Result<&[f64], QpError> {
        self.last = QpStats::default();
        check_finite("q", &self.q)?;
        check_finite("b", &self.b)?;
        if self.p_dirty {
            check_finite("P", &self.p_values)?;
            self.solver
                .update_P(&self.p_values)
                .map_err(|e| QpError::Update(e.to_string()))?;
            self.p_dirty = false;
        }
        if self.a_dirty {
            check_finite("A", &self.a_values)?;
            self.solver
                .update_A(&self.a_values)
                .map_err(|e| QpError::Update(e.to_string()))?;
            self.a_dirty = false;
        }
        self.solver
            .update_q(&self.q)
            .map_err(|e| QpError::Update(e.to_string()))?;
        self.solver
            .update_b(&self.b)
            .map_err(|e| QpError::Update(e.to_string()))?;
        let started = std::time::Instant::now();
        self.solver.solve();
        let solve_time = started.elapsed().as_secs_f64();
        let sol = &self.solver.solution;
        self.last = QpStats {
            status: sol.status,
            iterations: sol.iterations,
            objective: sol.obj_val,
            solve_time,
        };
        match sol.status {
            SolverStatus::Solved | SolverStatus::AlmostSolved => Ok(&self.solver.solution.x),
            s => Err(QpError::Status(s)),
        }
    }

    /// Figures of the last solve.
    pub fn stats(&self) -> &QpStats {
        &self.last
    }

    /// The last primal solution (meaningful after a successful solve).
    pub fn x(&self) -> &[f64] {
        &self.solver.solution.x
    }
}

fn find_entry(m: &CscMatrix<f64>, row: usize, col: usize) -> Option<usize> {
    if col >= m.n {
        return None;
    }
    let (lo, hi) = (m.colptr[col], m.colptr[col + 1]);
    m.rowval[lo..hi].binary_search(&row).ok().map(|k| lo + k)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// min (x−3)² + (y−1)² s.t. x + y = 2, x ≤ 1.5: the optimum is
    /// (1.5, 0.5) (the unconstrained one, (2, 0) on the line, violates x ≤ 1.5).
    fn small() -> (Qp, Row, Row) {
        let mut b = QpBuilder::new(2);
        b.add_tracking(0, 1.0, 3.0);
        b.add_tracking(1, 1.0, 1.0);
        let eq = b.add_eq(&[(0, 1.0), (1, 1.0)], 2.0);
        let le = b.add_le(&[(0, 1.0)], 1.5);
        (b.build(&SolverSettings::TUNED).unwrap(), eq, le)
    }

    #[test]
    fn solves_and_reuses_with_new_data() {
        let (mut qp, eq, le) = small();
        let x = qp.solve().unwrap().to_vec();
        assert!(
            (x[0] - 1.5).abs() < 1e-5 && (x[1] - 0.5).abs() < 1e-5,
            "{x:?}"
        );
        // Loosen the bound: the line optimum (2, 0) becomes feasible.
        qp.set_b(le, 5.0);
        let x = qp.solve().unwrap().to_vec();
        assert!((x[0] - 2.0).abs() < 1e-5 && x[1].abs() < 1e-5, "{x:?}");
        // Move the line to x + y = 4 and the target of y to 3: (2, 2)... the
        // projection of (3, 3) onto x + y = 4 is (2, 2).
        qp.set_b(eq, 4.0);
        qp.q_mut()[1] = -6.0;
        let x = qp.solve().unwrap().to_vec();
        assert!(
            (x[0] - 2.0).abs() < 1e-5 && (x[1] - 2.0).abs() < 1e-5,
            "{x:?}"
        );
        // Change a coefficient: 2x + y = 4 with targets (3, 3): minimise
        // (x−3)² + (4−2x−3)² → x = 1, y = 2.
        qp.set_a(eq, 0, 2.0).unwrap();
        let x = qp.solve().unwrap().to_vec();
        assert!(
            (x[0] - 1.0).abs() < 1e-5 && (x[1] - 2.0).abs() < 1e-5,
            "{x:?}"
        );
        assert!(qp.stats().iterations > 0);
    }

    #[test]
    fn infeasible_problem_is_an_error_not_a_panic() {
        let mut b = QpBuilder::new(1);
        b.add_square(0, 1.0);
        b.add_le(&[(0, 1.0)], -1.0); // x ≤ −1
        b.add_le(&[(0, -1.0)], -1.0); // x ≥ 1
        let mut qp = b.build(&SolverSettings::TUNED).unwrap();
        let err = qp.solve().unwrap_err();
        assert_eq!(err, QpError::Status(SolverStatus::PrimalInfeasible));
        assert_eq!(err.short_name(), "PrimalInfeasible");
    }

    #[test]
    fn non_finite_data_is_refused_before_solving() {
        let (mut qp, _, le) = small();
        qp.set_b(le, f64::NAN);
        let err = qp.solve().unwrap_err();
        assert!(matches!(err, QpError::NonFinite { what: "b", .. }), "{err}");
        assert_eq!(qp.stats().status, SolverStatus::Unsolved);
        // And the solver still works afterwards.
        qp.set_b(le, 1.5);
        assert!(qp.solve().is_ok());
    }

    #[test]
    fn entries_outside_the_pattern_are_refused() {
        let (mut qp, _, le) = small();
        assert!(matches!(
            qp.set_a(le, 1, 1.0),
            Err(QpError::NotInPattern { what: "A", .. })
        ));
        assert!(qp.set_p(0, 1, 1.0).is_err());
        assert!(qp.set_p(1, 1, 4.0).is_ok());
    }
}
