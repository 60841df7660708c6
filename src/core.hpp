#pragma once

// pkm-xval compiled reference core (Python module pinmodel._core).
//
// The closed-loop pipeline of pinmodel/kinematics.py and pinmodel/dynamics.py for a
// batch of task states, in one C++ loop on the Pinocchio library of the pin wheel:
//
//   Newton solve of [c(q); t(q) - x] = 0, limit checks, K = [J_c; J_t], G = K^-1 [0; I],
//   gamma = -K^-1 [Jdot_c qdot; Jdot_t qdot], frame Jacobians and accelerations,
//   inverse dynamics [S^T J_c^T] [F; lambda] = rnea - tau_f - J_ref^T w (friction by the
//   fixed point of Eqs. 28-30), joint reactions by subtree incidence, M (CRBA), M_red, h,
//   g, M_CI (Eq. 32), lambda_i and MCI (Eq. 33), and the linear term split of
//   compare.models.reference_batch.
//
// Per state: two evaluations of the joint placements and Jacobians in the Newton solve
// along a path (three for scattered states; joint_jacobians, Pinocchio's
// computeJointJacobians for other joint types), each step factoring K block by block
// where its pattern allows (BlockForm), then one world-frame pass over that solution's
// placements and joint Jacobians for the velocity, force and mass-matrix terms at
// qddot = 0 without gravity (world_pass; Pinocchio's RNEA and CRBA for other joint
// types); the dynamics at the actual qddot and with gravity follow by linearity.
//
// The Python reference (the oracle) computes the same quantities with more passes; the
// two agree to rounding (tests: <= 1e-12 relative per output). Nothing here is specific to one
// mechanism: the description (closures, frames, limits, friction elements) comes from
// pinmodel.ClosedLoopModel through pinmodel/compiled.py. Errors are returned per state
// as a status code plus an integer detail and a value; Python turns them into the same
// exceptions and messages as the Python path.
//
// Translation units, built in parallel (Ninja): this header (types, helpers, the Core
// class), core_build.cpp (construction from the description; the only one that includes
// Pinocchio's URDF parser, which alone costs a TU 1.1 GB of compiler memory),
// core_kernels.cpp (the per-state pipeline: one TU, so that the compiler can inline the
// kernels into each other as it did when all was one file) and core_module.cpp (the Python entry and the module). As one file the core
// needed 3.3 GB and ~3 min of one core to compile; split, the largest TU needs less and
// the cores work at once (docs/benchmarks.md, "Install").
// PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION (set by the pinocchio CMake targets) makes the
// algorithms link to the wheel's own instantiations.

#include <pinocchio/spatial.hpp>
#include <pinocchio/multibody.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/joint-configuration.hpp>

#include <Eigen/SVD>

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <utility>
#include <limits>
#include <stdexcept>
#include <string>
#include <thread>
#include <type_traits>
#include <vector>

namespace py = pybind11;
namespace pin = pinocchio;

namespace pkm
{

  using Model = pin::Model;
  using Data = pin::Data;
  using SE3 = pin::SE3;
  using Vec = Eigen::VectorXd;
  using Mat = Eigen::MatrixXd;
  using Mat6x = Eigen::Matrix<double, 6, Eigen::Dynamic>;
  using Mat3x = Eigen::Matrix<double, 3, Eigen::Dynamic>;
  using V3 = Eigen::Vector3d;
  using M3 = Eigen::Matrix3d;
  using V6 = Eigen::Matrix<double, 6, 1>;
  using RowMat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  using MapRow = Eigen::Map<RowMat>;
  using MapVec = Eigen::Map<Vec>;
  using CMapVec = Eigen::Map<const Vec>;

  constexpr double NaN = std::numeric_limits<double>::quiet_NaN();
  constexpr double Inf = std::numeric_limits<double>::infinity();
  constexpr pin::ReferenceFrame LWA = pin::LOCAL_WORLD_ALIGNED;
  constexpr size_t CACHE = 64; // solved states searched for the start of a random state

  // Per-state status (pinmodel/compiled.py maps them to urdf.errors exceptions).
  enum Status : int32_t
  {
    NOT_EVALUATED = -1, // a batch stopped at an earlier error
    OK = 0,
    ASSEMBLY = 1,          // value: Newton residual after max_newton iterations
    CONE_LIMIT = 2,        // detail: cone limit index, value: angle (rad)
    JOINT_LIMIT = 3,       // detail: joint limit index, value: joint coordinate
    URDF_LIMIT = 4,        // detail: q index, value: q
    SINGULAR_K = 5,        // value: cond_1 of [J_c; J_t]
    SINGULAR_J = 6,        // value: cond_1 of the actuator Jacobian
    SINGULAR_A = 7,        // value: cond_1 of [S^T J_c^T]
    FRICTION_DIVERGED = 8, // value: last relative change
  };

  // ------------------------------------------------------------------ small helpers
  // np.abs(v).max(): NaN if any entry is NaN.
  template<class D>
  double max_abs(const Eigen::MatrixBase<D> & v)
  {
    double m = 0.0;
    for (Eigen::Index i = 0; i < v.size(); ++i)
    {
      const double a = std::abs(v.derived().coeff(i));
      if (std::isnan(a))
        return NaN;
      if (a > m)
        m = a;
    }
    return m;
  }

  // np.abs(A).sum(axis=0).max(): the 1-norm, NaN-propagating.
  inline double norm1(const Mat & A)
  {
    double m = 0.0;
    for (Eigen::Index j = 0; j < A.cols(); ++j)
    {
      double s = 0.0;
      for (Eigen::Index i = 0; i < A.rows(); ++i)
        s += std::abs(A(i, j));
      if (std::isnan(s))
        return NaN;
      if (s > m)
        m = s;
    }
    return m;
  }

  // LU with partial pivoting for the small dense systems of one state (nv x nv, nt x nt):
  // unblocked, no allocation after the first use (Eigen's dynamic-size PartialPivLU and
  // its inverse cost a third of a state). Same pivot rule as LAPACK's getrf (largest
  // |a_ik|); an exactly zero pivot is numpy's LinAlgError ("singular matrix").
  // The loops are written once with the size as a template parameter (0: at run time)
  // and instantiated for the usual sizes, where the compiler unrolls them: the same
  // operations in the same order, hence the same bits.
  // Partial pivoting (LAPACK getrf's rule): the row of the largest |a_ik| in rows [k, end)
  // of column k (column-major, leading dimension n).
  inline int pivot_row(const double * a, int n, int k, int end)
  {
    int p = k;
    double best = std::abs(a[k + k * n]);
    for (int i = k + 1; i < end; ++i)
    {
      const double v = std::abs(a[i + k * n]);
      if (v > best)
      {
        best = v;
        p = i;
      }
    }
    return p;
  }

  // The multipliers l_ik = a_ik / a_kk over rows (k, end); false on an exactly zero pivot.
  inline bool scale_column(double * a, int n, int k, int end)
  {
    const double d = a[k + k * n];
    if (d == 0.0)
      return false;
    double * ck = a + k * n;
    for (int i = k + 1; i < end; ++i)
      ck[i] /= d;
    return true;
  }

  // Column j of the elimination step k over rows (k, end): a_ij -= l_ik a_kj.
  inline void eliminate(double * a, int n, int k, int end, int j)
  {
    double * cj = a + j * n;
    const double * ck = a + k * n;
    const double u = cj[k];
    if (u != 0.0)
      for (int i = k + 1; i < end; ++i)
        cj[i] -= ck[i] * u;
  }

  template<int N>
  bool lu_factor(double * a, int * piv, int nrt)
  {
    const int n = N > 0 ? N : nrt;
    bool ok = true;
    for (int k = 0; k < n; ++k)
    {
      const int p = pivot_row(a, n, k, n);
      piv[k] = p;
      if (p != k)
        for (int j = 0; j < n; ++j)
          std::swap(a[k + j * n], a[p + j * n]);
      if (!scale_column(a, n, k, n))
      {
        ok = false;
        continue;
      }
      for (int j = k + 1; j < n; ++j)
        eliminate(a, n, k, n, j);
    }
    return ok;
  }

  // b <- U^-1 L^-1 b for b already permuted (P b); entries before `first` are zero.
  template<int N>
  void lu_solve_permuted(const double * a, double * b, int first, int nrt)
  {
    const int n = N > 0 ? N : nrt;
    for (int j = first; j < n; ++j) // L y = P b, unit diagonal
    {
      const double y = b[j];
      if (y != 0.0)
      {
        const double * cj = a + j * n;
        for (int i = j + 1; i < n; ++i)
          b[i] -= cj[i] * y;
      }
    }
    for (int j = n - 1; j >= 0; --j) // U x = y
    {
      const double * cj = a + j * n;
      b[j] /= cj[j];
      const double x = b[j];
      if (x != 0.0)
        for (int i = 0; i < j; ++i)
          b[i] -= cj[i] * x;
    }
  }

  // the sizes of the shipped mechanisms (nt = 3, 6; nv = nc + nt = 12) at compile time
#define PKM_BY_SIZE(n, F, ...)                                                                        \
  ((n) == 3 ? F<3>(__VA_ARGS__) : (n) == 6 ? F<6>(__VA_ARGS__) : (n) == 12 ? F<12>(__VA_ARGS__)      \
                                                                 : F<0>(__VA_ARGS__))

  // A block upper-triangular form of a sparsity pattern: Kp(i, j) = K(pr[i], pc[j]) is
  // zero below its diagonal blocks, so that K = [J_c; J_t] of a parallel mechanism, whose
  // leg closures couple only their own joints and the platform's, factors block by block
  // (the 3UPS/UP: four 3 x 3 blocks instead of one 12 x 12). The same partial pivoting
  // within each block; the entries outside the pattern are exact zeros, so no pivot
  // would come from outside the block and nothing fills in. Found by a perfect matching
  // (rows to columns) and the strongly connected components of the rows' dependence on
  // each other's matched columns (Tarjan), in topological order.
  struct BlockForm
  {
    bool active = false;       // false: one dense block (or structurally singular)
    std::vector<int> pr, pc;   // row and column permutations
    std::vector<int> bend;     // per position: one past the end of its diagonal block
    std::vector<int> top;      // per column of U: first row that can be nonzero
    std::vector<int> bstart;   // per position: start of its diagonal block
    std::vector<std::vector<int>> cols; // per position: the later columns its block has entries in
    std::vector<std::pair<int, int>> nz; // Ap's entries that can be nonzero: (Ap index, A index)
    std::vector<int> lo;       // per position k: first row that can be nonzero in Ap^-1 e_k
    std::vector<int> sizes;    // the diagonal blocks, in order

    explicit BlockForm(const std::vector<std::vector<char>> & S = {})
    {
      const int n = (int)S.size();
      if (n == 0)
        return;
      std::vector<int> rmatch((size_t)n, -1), cmatch((size_t)n, -1);
      std::vector<char> seen;
      std::function<bool(int)> augment = [&](int r) {
        for (int c = 0; c < n; ++c)
          if (S[(size_t)r][(size_t)c] && !seen[(size_t)c])
          {
            seen[(size_t)c] = 1;
            if (cmatch[(size_t)c] < 0 || augment(cmatch[(size_t)c]))
            {
              cmatch[(size_t)c] = r;
              rmatch[(size_t)r] = c;
              return true;
            }
          }
        return false;
      };
      for (int r = 0; r < n; ++r)
      {
        seen.assign((size_t)n, 0);
        if (!augment(r))
          return; // structurally singular: left to the dense factorisation to report
      }
      // row r depends on row r2 when r has an entry in the column matched to r2
      std::vector<int> index((size_t)n, -1), low((size_t)n, 0), stack, comp((size_t)n, -1);
      std::vector<char> on((size_t)n, 0);
      std::vector<std::vector<int>> comps; // emitted dependencies first
      int counter = 0;
      std::function<void(int)> visit = [&](int r) {
        index[(size_t)r] = low[(size_t)r] = counter++;
        stack.push_back(r);
        on[(size_t)r] = 1;
        for (int c = 0; c < n; ++c)
        {
          if (!S[(size_t)r][(size_t)c])
            continue;
          const int r2 = cmatch[(size_t)c];
          if (index[(size_t)r2] < 0)
          {
            visit(r2);
            low[(size_t)r] = std::min(low[(size_t)r], low[(size_t)r2]);
          }
          else if (on[(size_t)r2])
            low[(size_t)r] = std::min(low[(size_t)r], index[(size_t)r2]);
        }
        if (low[(size_t)r] == index[(size_t)r])
        {
          std::vector<int> cc;
          int t;
          do
          {
            t = stack.back();
            stack.pop_back();
            on[(size_t)t] = 0;
            cc.push_back(t);
          } while (t != r);
          std::sort(cc.begin(), cc.end());
          comps.push_back(cc);
        }
      };
      for (int r = 0; r < n; ++r)
        if (index[(size_t)r] < 0)
          visit(r);
      if (comps.size() < 2)
        return;
      std::reverse(comps.begin(), comps.end()); // a block before the blocks it depends on
      std::vector<int> start((size_t)n);
      for (const auto & cc : comps)
      {
        const int s0 = (int)pr.size();
        for (int r : cc)
        {
          start[pr.size()] = s0;
          pr.push_back(r);
          pc.push_back(rmatch[(size_t)r]);
        }
        sizes.push_back((int)cc.size());
        for (size_t i = (size_t)s0; i < pr.size(); ++i)
          bend.push_back((int)pr.size());
      }
      // column j of U: rows of the blocks up to j's with an entry in it (the elimination
      // inside a block spreads an entry of one of its rows over all of them)
      top.assign((size_t)n, 0);
      for (int j = 0; j < n; ++j)
      {
        int t = start[(size_t)j];
        for (int i = 0; i < start[(size_t)j]; ++i)
          if (S[(size_t)pr[(size_t)i]][(size_t)pc[(size_t)j]])
          {
            t = start[(size_t)i];
            break;
          }
        top[(size_t)j] = t;
      }
      bstart = start;
      cols.resize((size_t)n);
      for (int k = 0; k < n; ++k)
        for (int j = k + 1; j < n; ++j)
        {
          bool any = start[(size_t)j] == start[(size_t)k];
          for (int i = start[(size_t)k]; i < bend[(size_t)k] && !any; ++i)
            any = S[(size_t)pr[(size_t)i]][(size_t)pc[(size_t)j]];
          if (any)
            cols[(size_t)k].push_back(j);
        }
      // Ap^-1 e_k: L^-1 keeps it in k's block, each nonzero x_j of the back substitution
      // reaches the rows from top[j] on: the rows from the fixed point of lo = min top[lo:]
      lo.resize((size_t)n);
      for (int k = 0; k < n; ++k)
      {
        int l = start[(size_t)k], prev = -1;
        while (l != prev)
        {
          prev = l;
          for (int j = l; j < bend[(size_t)k]; ++j)
            l = std::min(l, top[(size_t)j]);
        }
        lo[(size_t)k] = l;
      }
      for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i)
          if (S[(size_t)pr[(size_t)i]][(size_t)pc[(size_t)j]])
            nz.emplace_back(i + j * n, pr[(size_t)i] + pc[(size_t)j] * n);
      active = true;
    }
  };

  struct SmallLU
  {
    Mat LU; // column-major: LU(i, j) = a[i + j n]
    std::vector<int> piv;
    bool singular = false;
    const BlockForm * bf = nullptr; // factor block by block (the permuted matrix) if set

    bool factor(const Mat & A)
    {
      const int n = (int)A.rows();
      piv.resize((size_t)n);
      if (bf)
        singular = !factor_blocks(A);
      else
      {
        LU = A;
        singular = !PKM_BY_SIZE(n, lu_factor, LU.data(), piv.data(), n);
      }
      return !singular;
    }

    // b <- A^-1 b for a contiguous b (after a successful factor)
    void solve(double * b) const
    {
      const int n = (int)LU.rows();
      if (bf)
      {
        double * t = t_.data();
        for (int i = 0; i < n; ++i)
          t[i] = b[bf->pr[(size_t)i]];
        for (int k = 0; k < n; ++k)
          if (piv[(size_t)k] != k)
            std::swap(t[k], t[piv[(size_t)k]]);
        solve_blocks(t, 0, n, 0);
        for (int j = 0; j < n; ++j)
          b[bf->pc[(size_t)j]] = t[j];
        return;
      }
      for (int k = 0; k < n; ++k)
        if (piv[(size_t)k] != k)
          std::swap(b[k], b[piv[(size_t)k]]);
      PKM_BY_SIZE(n, lu_solve_permuted, LU.data(), b, 0, n);
    }

    template<class V>
    void solve_in_place(V & b) const
    {
      solve(b.data());
    }

    void inverse(Mat & Ainv)
    {
      const int n = (int)LU.rows();
      Ainv.setZero(n, n);
      // P e_j is the unit vector at position perm^-1(j): follow the row swaps
      std::vector<int> & pos = pos_;
      pos.resize((size_t)n);
      for (int i = 0; i < n; ++i)
        pos[(size_t)i] = i;
      for (int k = 0; k < n; ++k)
        std::swap(pos[(size_t)k], pos[(size_t)piv[(size_t)k]]);
      // pos[i] = original row now at position i; column j of P I has its 1 where pos[i] == j
      if (bf) // A^-1 = P_c Ap^-1 P_r: A^-1(pc[i], pr[j]) = Ap^-1(i, j)
      {
        double * t = t_.data();
        for (int i = 0; i < n; ++i)
        {
          const int l = bf->lo[(size_t)i], e = bf->bend[(size_t)i]; // the rows it can reach
          std::fill(t + l, t + e, 0.0);
          t[i] = 1.0;
          solve_blocks(t, i, e, l);
          double * col = Ainv.data() + (size_t)bf->pr[(size_t)pos[(size_t)i]] * (size_t)n;
          for (int r = l; r < e; ++r)
            col[bf->pc[(size_t)r]] = t[r];
        }
        return;
      }
      for (int i = 0; i < n; ++i)
      {
        double * b = Ainv.data() + pos[(size_t)i] * n;
        b[i] = 1.0;
        PKM_BY_SIZE(n, lu_solve_permuted, LU.data(), b, i, n);
      }
    }

  private:
    std::vector<int> pos_;
    mutable std::vector<double> t_;

    // lu_factor on Ap = A(pr, pc), its rows and updates bounded by the diagonal blocks
    bool factor_blocks(const Mat & A)
    {
      const int n = (int)A.rows();
      LU.resize(n, n);
      t_.resize((size_t)n);
      double * a = LU.data();
      const double * src = A.data();
      std::fill(a, a + (size_t)n * (size_t)n, 0.0);
      for (const auto & e : bf->nz) // outside the pattern A is an exact zero
        a[e.first] = src[e.second];
      bool ok = true;
      for (int k = 0; k < n; ++k)
      {
        const int e = bf->bend[(size_t)k];
        const int p = pivot_row(a, n, k, e);
        piv[(size_t)k] = p;
        if (p != k) // both rows: zero left of their block and where the block has no entries
        {
          for (int j = bf->bstart[(size_t)k]; j <= k; ++j)
            std::swap(a[k + j * n], a[p + j * n]);
          for (int j : bf->cols[(size_t)k])
            std::swap(a[k + j * n], a[p + j * n]);
        }
        if (!scale_column(a, n, k, e))
        {
          ok = false;
          continue;
        }
        if (e == k + 1)
          continue; // last row of its block: nothing to eliminate
        for (int j : bf->cols[(size_t)k])
          eliminate(a, n, k, e, j);
      }
      return ok;
    }

    // lu_solve_permuted for the block form: L is block diagonal, U's column j starts at
    // top[j]; b is zero before `first` and from `last` on, the solution before `lo`
    void solve_blocks(double * b, int first, int last, int lo) const
    {
      const int n = (int)LU.rows();
      const double * a = LU.data();
      for (int j = first; j < last; ++j)
      {
        const double y = b[j];
        if (y != 0.0)
        {
          const double * cj = a + j * n;
          for (int i = j + 1, e = bf->bend[(size_t)j]; i < e; ++i)
            b[i] -= cj[i] * y;
        }
      }
      for (int j = last - 1; j >= lo; --j)
      {
        if (b[j] == 0.0) // 0 / u_jj: the rows of a unit vector's block only
          continue;
        const double * cj = a + j * n;
        b[j] /= cj[j];
        const double x = b[j];
        for (int i = bf->top[(size_t)j]; i < j; ++i)
          b[i] -= cj[i] * x;
      }
    }
  };

  // cond1(A, inv(A)) of kinematics.cond1, inf when A is exactly singular (numpy's
  // LinAlgError); Ainv is the inverse.
  inline double cond1(const Mat & A, SmallLU & lu, Mat & Ainv)
  {
    if (!lu.factor(A))
      return Inf;
    lu.inverse(Ainv);
    return norm1(A) * norm1(Ainv);
  }

  // ------------------------------------------------------------------ small products
  // Dense products of the small per-state matrices (nv, nt ~ 3-30) on column-major
  // storage, in the order the compiler vectorises. Eigen's dynamic-size products cost
  // 5-10 instructions per multiply-add at these sizes (a tenth of a state in all).
  // C = alpha A B (+ C if acc); A: m x k (lda), B: k x n (ldb), C: m x n (ldc).
  template<int M>
  void gemm_m(const double * A, const double * B, double * C, int mrt, int k, int n, int lda, int ldb, int ldc,
              bool acc, double alpha)
  {
    const int m = M > 0 ? M : mrt;
    for (int j = 0; j < n; ++j)
    {
      double * c = C + (size_t)j * ldc;
      if (!acc)
        for (int i = 0; i < m; ++i)
          c[i] = 0.0;
      for (int p = 0; p < k; ++p)
      {
        const double b = alpha * B[p + (size_t)j * ldb];
        const double * a = A + (size_t)p * lda;
        for (int i = 0; i < m; ++i)
          c[i] += a[i] * b;
      }
    }
  }

  inline void gemm(const double * A, const double * B, double * C, int m, int k, int n, int lda, int ldb,
                   int ldc, bool acc = false, double alpha = 1.0)
  {
    PKM_BY_SIZE(m, gemm_m, A, B, C, m, k, n, lda, ldb, ldc, acc, alpha);
  }

  // C = A^T B (+ C if acc); A: k x m (lda), B: k x n (ldb), C: m x n (ldc).
  template<int K>
  void gemm_tn_k(const double * A, const double * B, double * C, int m, int krt, int n, int lda, int ldb,
                 int ldc, bool acc)
  {
    const int k = K > 0 ? K : krt;
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < m; ++i)
      {
        const double * a = A + (size_t)i * lda;
        const double * b = B + (size_t)j * ldb;
        double s = 0.0;
        for (int p = 0; p < k; ++p)
          s += a[p] * b[p];
        C[i + (size_t)j * ldc] = acc ? C[i + (size_t)j * ldc] + s : s;
      }
  }

  inline void gemm_tn(const double * A, const double * B, double * C, int m, int k, int n, int lda, int ldb,
                      int ldc, bool acc = false)
  {
    PKM_BY_SIZE(k, gemm_tn_k, A, B, C, m, k, n, lda, ldb, ldc, acc);
  }

  // Eigen-typed forms (column-major dynamic matrices and vectors; outputs sized here).
  inline void mul(const Mat & A, const Mat & B, Mat & C)
  {
    C.resize(A.rows(), B.cols());
    gemm(A.data(), B.data(), C.data(), (int)A.rows(), (int)A.cols(), (int)B.cols(), (int)A.rows(),
         (int)B.rows(), (int)C.rows());
  }
  inline void mul_tn(const Mat & A, const Mat & B, Mat & C) // C = A^T B
  {
    C.resize(A.cols(), B.cols());
    gemm_tn(A.data(), B.data(), C.data(), (int)A.cols(), (int)A.rows(), (int)B.cols(), (int)A.rows(),
            (int)B.rows(), (int)C.rows());
  }
  template<class Y>
  inline void fit(Y & y, Eigen::Index n)
  {
    if constexpr (std::is_same_v<Y, Vec>)
      y.resize(n); // no-op at the same size
  }
  template<class X, class Y>
  inline void mul(const Mat & A, const X & x, Y & y, bool acc = false, double alpha = 1.0) // y = alpha A x
  {
    fit(y, A.rows());
    gemm(A.data(), x.data(), y.data(), (int)A.rows(), (int)A.cols(), 1, (int)A.rows(), (int)A.cols(),
         (int)A.rows(), acc, alpha);
  }
  template<class X, class Y>
  inline void mul_tn(const Mat & A, const X & x, Y & y) // y = A^T x
  {
    fit(y, A.cols());
    gemm_tn(A.data(), x.data(), y.data(), (int)A.cols(), (int)A.rows(), 1, (int)A.rows(), (int)A.rows(),
            (int)A.cols());
  }

  // Row-wise cross product, same formula as dynamics._cross_rows.
  inline V3 cross(const V3 & a, const V3 & b)
  {
    return V3(a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]);
  }

  // dynamics._unit: w / |w| (0 below zero_rate), or w / sqrt(|w|^2 + smooth^2).
  template<class V>
  V unit(const V & w, double smooth, double zero_rate)
  {
    const double n = w.norm();
    if (smooth > 0)
      return w / std::sqrt(n * n + smooth * smooth);
    if (n > zero_rate)
      return w / n;
    return V::Zero(w.size());
  }

  // A spatial inertia about the world origin, world axes, in its additive form: mass m,
  // first moment h = m c, rotational inertia I_O = I_c + m (|c|^2 1 - c c^T). The
  // composite inertias of the subtrees are plain sums; pinocchio::Inertia (about the
  // centre of mass) recombines the parallel-axis terms on every addition and product.
  struct WorldInertia
  {
    double m = 0.0;
    V3 h = V3::Zero();
    M3 I = M3::Zero();

    // inertia Y of a body at placement M (Y about the body's centre, in its axes)
    static WorldInertia of(const SE3 & M, const pin::Inertia & Y)
    {
      WorldInertia w;
      const M3 & R = M.rotation();
      const V3 c = R * Y.lever() + M.translation();
      w.m = Y.mass();
      w.h = w.m * c;
      const M3 RI = R * Y.inertia().matrix();
      const double cc = c.squaredNorm();
      for (int a = 0; a < 3; ++a) // symmetric: the upper triangle, mirrored
        for (int b = a; b < 3; ++b)
        {
          const double v = RI.row(a).dot(R.row(b)) - w.m * c[a] * c[b] + (a == b ? w.m * cc : 0.0);
          w.I(a, b) = v;
          w.I(b, a) = v;
        }
      return w;
    }

    WorldInertia & operator+=(const WorldInertia & o)
    {
      m += o.m;
      h += o.h;
      I += o.I;
      return *this;
    }

    // momentum of the twist v (at the origin): (m v - h x w, h x v + I_O w)
    pin::Force operator*(const pin::Motion & v) const
    {
      return pin::Force(V3(m * v.linear() - h.cross(v.angular())), V3(h.cross(v.linear()) + I * v.angular()));
    }
  };

  // ------------------------------------------------------------------ description
  // A joint of the kinematics pass (Core::joint_jacobians): revolute or prismatic about a
  // constant axis a of its frame, placed by (R, p) in its parent's frame.
  struct KinJoint
  {
    int type = 0; // 1 revolute, 2 prismatic
    int axis = -1; // 0, 1, 2: a is the x, y, z unit vector; -1: any unit a
    V3 a = V3::Zero();
    M3 R = M3::Identity();
    V3 p = V3::Zero();
    bool rot_id = true, pos_zero = true; // (R, p) = (1, 0): most joints of a URDF leg
    int parent = 0, iq = 0, iv = 0;
  };

  struct Closure
  {
    bool six;
    int f1, f2;
    std::vector<int> axes;
    int row0;
  };

  struct Cone
  {
    int f1, f2;
    V3 a1, a2;
    double cos_max;
    int j1 = 0, j2 = 0; // the frames' joints
    V3 b1, b2;          // a1, a2 in their joints' frames (the frame placements' rotations applied)
  };

  struct JointLimit
  {
    int iv;
    double lo, hi;
  };

  enum FrictionType
  {
    REVOLUTE_PAIR = 0,
    SPHERICAL = 1,
    PRISMATIC = 2
  };

  struct Friction
  {
    int type;
    std::vector<int> iv;
    std::vector<double> radii;
    double mu_c, mu_v;
    int reaction; // row of the joint-force table (joint id - 1): revolute pair, prismatic
    int closure;  // spherical
    int b1, b2;   // spherical: body frames of the closure's link1, link2
    bool relative;
  };

  struct Options
  {
    bool friction = false, gravity = true, check = true, kinematics = true, reduced = true;
    bool decompose = false, has_wrench = false, stop_on_error = true;
    V6 wrench = V6::Zero();
    // per state (row k): external wrench at the reference point (N x 6, overrides wrench)
    // and generalised forces added to the tree (N x nv); null when not given
    const double * wrenches = nullptr;
    const double * tau_extra = nullptr;
    // joint springs and dampers (nv each, empty: none): tau_p = -k (q - q_ref) - d qdot
    std::vector<double> spring_k, spring_ref, damping;
    // 0: path (predictor near the previous state, else its q), 1: previous q, 2: home,
    // 3: auto (path near the previous state, else from the nearest solved state)
    int warm = 0;
    int predictor = 2;
    // idle DOFs (pinmodel.idle): the last n_idle task coordinates, which are also the last
    // n_idle actuated joints, carry no generalised force; their accelerations in xddot are
    // replaced by those of the dynamics (output xddot)
    int n_idle = 0;
    double near = 0.05;
    double smooth = 0.0, zero_rate = 1e-12, ftol = 1e-12;
    int fmax = 200;
    int threads = 1;
    std::vector<int> ang_frames, pt_frames, rot_frames;
    std::vector<int64_t> order; // visiting order of the states (empty: 0..N-1)
    bool pinocchio_passes = false; // the RNEA + CRBA path even where world_pass applies (tests)
    bool dense_lu = false;         // K factored as one dense block even where kform applies (tests)
  };

  // Output buffers (row-major, state-major); null when not requested.
  struct Out
  {
    int32_t *status = nullptr, *detail = nullptr, *newton = nullptr, *fric_it = nullptr;
    double * value = nullptr;
    double *q = nullptr, *qdot = nullptr, *qddot = nullptr, *gamma = nullptr, *G = nullptr,
           *J = nullptr, *cond_K = nullptr, *residual = nullptr;
    double *F = nullptr, *lam = nullptr, *tau_f = nullptr, *jforce = nullptr, *jmoment = nullptr,
           *fric_change = nullptr, *power = nullptr;
    double *M_red = nullptr, *h = nullptr, *g = nullptr, *M_CI = nullptr, *lam_ci = nullptr,
           *MCI = nullptr, *A_task = nullptr, *xddot = nullptr;
    double *ang_J = nullptr, *ang_a = nullptr, *pt_J = nullptr, *pt_a = nullptr, *rot = nullptr;
    double *sol_M = nullptr, *sol_C = nullptr, *sol_G = nullptr, *sol_nof = nullptr;
    // every output array as (first byte, bytes per state): the rows run() prefetches
    std::vector<std::pair<char *, size_t>> rows;
  };

  // Per-thread scratch (one pinocchio::Data each).
  struct Work
  {
    Data data;
    Vec q, qn, r, dq, qdot, qddot, gamma, drift, zero, b0, sol, sol_new, tau_f, nle, gq, tmp_v, tmp_v2;
    Vec x, xd, xdd, dx, b0raw;
    V6 wk = V6::Zero();  // the external wrench of the state being solved
    bool has_wk = false;
    std::vector<V3> kp; // positions of the kinematics output point frames
    std::vector<double> Phi; // per body: J_body G (6 x nt, column-major), the output frames' rows
    std::vector<V6> Gam;     // per body: J_body gamma
    Mat K, Kinv, G, J, Jinv, Ainv, M, M_red, M_CI, MG, T1, T2, GJ, SKc, X2;
    Mat6x Jf1, Jf2;
    Mat MGs, Bss; // idle DOFs: M G over the idle columns, B_ss = (J^-T G^T M G) over the idle rows and columns
    Vec Fs, sdd;
    SmallLU luK, luJ, luN;
    bool pinocchio_kinematics = false; // computeJointJacobians even where Core::kin applies
    // previous accepted state (warm start)
    bool has_prev = false, has_prev2 = false; // prev2: the previous state was itself predicted
    std::vector<Vec> cache_x, cache_q;         // recently solved states (warm = auto)
    std::vector<Mat> cache_G;
    size_t cache_next = 0;
    Vec prev_q, prev_x, prev_dx;
    Mat prev_G, prev_G0;
    // quantities at q reused after the velocity passes
    Mat Jref;                                  // 6 x nv
    std::vector<Mat3x> sJ1, sJd;               // spherical friction: J_omega,1 and J_omega,1 - J_omega,2
    std::vector<M3> sR1;                       // spherical friction: link1 rotation
    std::vector<V3> pe;                        // prismatic friction: joint axis (world)
    std::vector<V3> P;                         // application points (world)
    std::vector<V3> O, F0, M0, Fj, Mj;         // per joint: origin, tree wrench, reaction
    std::vector<V3> Wf, Wc, PF;                // per application: force, couple, moment about O
    std::vector<V3> sph;                       // spherical couples per closure
    // tree_wrenches: qddot part of the subtree accelerations and wrenches (world, origin)
    std::vector<pin::Motion, Eigen::aligned_allocator<pin::Motion>> Aq, ov, oa; // ov, oa: drift()
    std::vector<pin::Force, Eigen::aligned_allocator<pin::Force>> Own, Sq, of; // of: subtree wrench, qddot = 0
    std::vector<WorldInertia> oY;                                          // composite inertias (world)
    std::vector<char> sph_set;
    std::vector<double> power;
    Work(const Model & model)
    : data(model)
    {
    }
  };

  class Core
  {
  public:
    Model model, model0; // model0: zero gravity (gravity=False solves)
    int nq = 0, nv = 0, nc = 0, nt = 0, na = 0, nj = 0;
    std::vector<Closure> closures;
    std::vector<int> act_v, coord_v, ref_axes;
    int ref_frame = 0;
    std::vector<Cone> cones;
    std::vector<JointLimit> jlims;
    Vec q_lower, q_upper, q_home;
    std::vector<Friction> fric;
    Mat incidence; // nj x n_app
    std::vector<int> app_frames;
    // sing_cond: the singularity rule on J; numeric_cond: the guard of the other inverted
    // matrices (K, the force matrix A), both from urdf/workspace.py as in the Python reference
    double pos_tol = 1e-13, sing_cond = 1e9, numeric_cond = 1e12;
    int max_newton = 60;
    std::vector<std::vector<int>> support_cols; // per joint: velocity indices of its supporting joints
    bool world_ok = true; // every joint's motion subspace is constant in its frame (world_pass applies)
    BlockForm kform;      // block form of K's pattern (the Newton and K^-1 factorisations)
    std::vector<KinJoint> kin; // the kinematics pass's joints (empty: Pinocchio's computeJointJacobians)
    std::vector<std::vector<int>> m_rows; // per column of M: the rows that can be nonzero (same branch)
    std::vector<int> jv, jn;   // per joint: first velocity index, dimension (the joint variant's
                               // idx_v() and nv() dispatch through a visitor on every call)

    Core(const std::string & urdf, const py::dict & d);

    SE3 oMf(const Data & data, int fid) const
    {
      const auto & fr = model.frames[(size_t)fid];
      return data.oMi[fr.parentJoint] * fr.placement;
    }

    void frame_jacobian(Data & data, int fid, Mat6x & Jout) const
    {
      Jout.setZero();
      pin::getFrameJacobian(model, data, (pin::FrameIndex)fid, LWA, Jout);
    }

    // World rotation of a frame: the rotation of oMi * placement without its translation
    M3 frame_rotation(const Data & data, int fid) const
    {
      const auto & fr = model.frames[(size_t)fid];
      return data.oMi[fr.parentJoint].rotation() * fr.placement.rotation();
    }

    // World position of a frame: the translation of oMi * placement without its rotation
    // product (point closures and application points need no more).
    V3 frame_point(const Data & data, int fid) const
    {
      const auto & fr = model.frames[(size_t)fid];
      const SE3 & M = data.oMi[fr.parentJoint];
      return M.rotation() * fr.placement.translation() + M.translation();
    }

    // Rows of the LOCAL_WORLD_ALIGNED frame Jacobian straight from data.J (joint columns
    // (v_j, w_j) in world axes at the world origin): linear row a of a point p is
    // v_j + w_j x p, angular row a is w_j, for the columns supporting the frame's joint
    // and zero elsewhere. It is what getFrameJacobian computes (the same operations), but
    // without its 6 x nv copy and zeroing: the Newton evaluations call it for every
    // closure row, and it was a third of an evaluation. `sign` adds (+1) or subtracts (-1).
    // Rows row0 + i (axis axes[i]) of K, one pass over the frame's columns.
    void add_point_rows(const Data & data, int fid, const V3 & p, const std::vector<int> & axes, int row0,
                        double sign, Mat & K) const
    {
      for (int c : support_cols[(size_t)model.frames[(size_t)fid].parentJoint])
      {
        const auto col = data.J.col(c);
        const double v[3] = {col[0] + (col[4] * p[2] - col[5] * p[1]), col[1] + (col[5] * p[0] - col[3] * p[2]),
                             col[2] + (col[3] * p[1] - col[4] * p[0])};
        double * kc = K.data() + (size_t)c * (size_t)K.rows() + row0;
        for (size_t i = 0; i < axes.size(); ++i)
          kc[i] += sign * v[axes[i]];
      }
    }

    // J_i v_i: the spatial motion (world, at the origin) that joint i's own components of
    // v (qdot or qddot) give its body.
    pin::Motion joint_motion(const Data & data, size_t i, const Vec & v) const
    {
      const int iv = jv[i], nvj = jn[i];
      if (nvj == 1)
        return pin::Motion(V6(data.J.col(iv) * v[iv]));
      return pin::Motion(V6(data.J.middleCols(iv, nvj).lazyProduct(v.segment(iv, nvj))));
    }

    // Angular rows (3 x nv) of a frame: the sum of w_j over the supporting columns.
    void angular_rows(const Data & data, int fid, Mat3x & out) const
    {
      out.setZero(3, nv);
      for (int c : support_cols[(size_t)model.frames[(size_t)fid].parentJoint])
        out.col(c) = data.J.col(c).tail<3>();
    }


    void joint_jacobians(Work & w) const;

    // y (+)= M x over M's pattern (m_rows): the same sums in the same order as the dense
    // product, without the products with M's structural zeros
    void mul_M(const Mat & M, const double * x, double * y, bool acc) const
    {
      if (!acc)
        std::fill(y, y + nv, 0.0);
      for (int j = 0; j < nv; ++j)
      {
        const double xj = x[j];
        const double * mj = M.data() + (size_t)j * (size_t)nv;
        for (int i : m_rows[(size_t)j])
          y[i] += mj[i] * xj;
      }
    }

    // pinocchio::integrate; q + v where every joint is revolute or prismatic of one
    // coordinate (the kinematics pass's joints), which is what it computes for them
    void integrate(const Vec & q, const Vec & v, Vec & out) const
    {
      if (kin.empty())
        pin::integrate(model, q, v, out);
      else
        out = q + v;
    }
    void residual_and_jacobian(Work & w, const Vec & x) const;
    int newton(Work & w, const Vec & x, int & iters, double & err) const;
    void drift(Work & w) const;
    V3 point_acceleration(const Work & w, int fid) const;
    void tree_wrenches(Work & w, bool gravity) const;
    void world_pass(Work & w) const;
    void pinocchio_passes(Work & w) const;
    void internal_wrenches(Work & w, const double * lam, const Options & o) const;
    void friction_terms(Work & w, const double * lam, const Options & o, Vec & tau) const;
    void rnea_rhs(Work & w, const Options & o, size_t k) const;
    void idle_accelerations(Work & w, const Options & o, size_t k) const;
    int32_t solve_one(Work & w, const double * x, const double * xd, const double * xdd,
                      const Options & o, const Out & out, size_t k, int32_t & detail,
                      double & value) const;
    void run(const double * X, const double * XD, const double * XDD, size_t n0, size_t n1,
             const Options & o, const Out & out) const;
    void nan_row(const Options & o, const Out & out, size_t k) const;

    py::dict evaluate(py::array_t<double, py::array::c_style | py::array::forcecast> X,
                      py::array_t<double, py::array::c_style | py::array::forcecast> XD,
                      py::array_t<double, py::array::c_style | py::array::forcecast> XDD,
                      const py::dict & opts);
  };

} // namespace pkm
