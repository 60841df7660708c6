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
// One translation unit on purpose: the Pinocchio algorithm headers dominate the compile
// time (minutes), and PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION (set by the pinocchio CMake
// targets) makes the algorithms link to the wheel's own instantiations.

#include <pinocchio/spatial.hpp>
#include <pinocchio/multibody.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/joint-configuration.hpp>
#include <pinocchio/parsers/urdf.hpp>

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
           *MCI = nullptr, *A_task = nullptr;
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

  // ------------------------------------------------------------------ construction
  template<class T>
  T get(const py::dict & d, const char * key)
  {
    if (!d.contains(key))
      throw std::invalid_argument(std::string("compiled core description lacks key '") + key + "'");
    return d[key].cast<T>();
  }

  Core::Core(const std::string & urdf, const py::dict & d)
  {
    pin::urdf::buildModelFromXML(urdf, model);
    // the description must be the same tree as the Python model's: same joints, same
    // placements and inertias (both parsed by the same library from the same text)
    const auto names = get<std::vector<std::string>>(d, "joint_names");
    if (names.size() != model.names.size())
      throw std::runtime_error("compiled core: joint count differs from the Python model");
    for (size_t j = 0; j < names.size(); ++j)
      if (names[j] != model.names[j])
        throw std::runtime_error("compiled core: joint '" + model.names[j] + "' differs from '" + names[j] + "'");
    const auto placements = get<std::vector<std::vector<double>>>(d, "joint_placements");
    const auto inertias = get<std::vector<std::vector<double>>>(d, "inertias");
    for (size_t j = 0; j < names.size(); ++j)
    {
      Eigen::Matrix4d H = model.jointPlacements[j].toHomogeneousMatrix();
      const Eigen::Matrix<double, 10, 1> pi = model.inertias[j].toDynamicParameters();
      for (int a = 0; a < 16; ++a)
        if (H(a / 4, a % 4) != placements[j][(size_t)a])
          throw std::runtime_error("compiled core: placement of joint '" + names[j] + "' differs");
      for (int a = 0; a < 10; ++a)
        if (pi[a] != inertias[j][(size_t)a])
          throw std::runtime_error("compiled core: inertia of joint '" + names[j] + "' differs");
    }
    // frames: the parsed ones must equal the Python model's, the rest (closure points,
    // reference point, centroids, link frames) are added with the same placements
    const auto frames = get<py::list>(d, "frames");
    const size_t n_parsed = model.frames.size();
    if (frames.size() < n_parsed)
      throw std::runtime_error("compiled core: the Python model has fewer frames than the parsed URDF");
    for (size_t i = 0; i < frames.size(); ++i)
    {
      auto t = frames[i].cast<py::tuple>();
      const auto name = t[0].cast<std::string>();
      const auto joint = t[1].cast<int>();
      const auto parent = t[2].cast<int>();
      const auto H = t[3].cast<std::vector<double>>();
      M3 R;
      V3 p;
      for (int a = 0; a < 3; ++a)
      {
        for (int b = 0; b < 3; ++b)
          R(a, b) = H[(size_t)(4 * a + b)];
        p[a] = H[(size_t)(4 * a + 3)];
      }
      if (i < n_parsed)
      {
        const auto & fr = model.frames[i];
        if (fr.name != name || (int)fr.parentJoint != joint || fr.placement.rotation() != R
            || fr.placement.translation() != p)
          throw std::runtime_error("compiled core: frame '" + name + "' differs from the parsed URDF");
      }
      else
        // massless points, not appended to the joint's inertia (as pinmodel/model.py adds them)
        model.addFrame(pin::Frame(name, (pin::JointIndex)joint, (pin::FrameIndex)parent, SE3(R, p), pin::OP_FRAME),
                       false);
    }
    nq = model.nq;
    nv = model.nv;
    nj = model.njoints - 1;
    const auto arm = get<std::vector<double>>(d, "armature");
    const auto grav = get<std::vector<double>>(d, "gravity");
    for (int i = 0; i < nv; ++i)
      model.armature[i] = arm[(size_t)i];
    model.gravity.linear(V3(grav[0], grav[1], grav[2]));
    model0 = model;
    model0.gravity.linear(V3::Zero());
    q_lower = CMapVec(get<std::vector<double>>(d, "q_lower").data(), nq);
    q_upper = CMapVec(get<std::vector<double>>(d, "q_upper").data(), nq);
    q_home = CMapVec(get<std::vector<double>>(d, "q_home").data(), nq);

    int row = 0;
    for (const auto & c : get<py::list>(d, "closures"))
    {
      auto t = c.cast<py::tuple>();
      Closure cl{t[0].cast<bool>(), t[1].cast<int>(), t[2].cast<int>(), t[3].cast<std::vector<int>>(), row};
      row += (int)cl.axes.size();
      closures.push_back(cl);
    }
    nc = row;
    act_v = get<std::vector<int>>(d, "act_v");
    coord_v = get<std::vector<int>>(d, "coord_v");
    ref_axes = get<std::vector<int>>(d, "ref_axes");
    ref_frame = get<int>(d, "ref_frame");
    na = (int)act_v.size();
    nt = coord_v.empty() ? (int)ref_axes.size() : (int)coord_v.size();
    if (nc + nt != nv || na != nt)
      throw std::runtime_error("compiled core: closure rows + task coordinates != nv");
    for (const auto & c : get<py::list>(d, "cones"))
    {
      auto t = c.cast<py::tuple>();
      auto a1 = t[2].cast<std::vector<double>>(), a2 = t[3].cast<std::vector<double>>();
      Cone cn{t[0].cast<int>(), t[1].cast<int>(), V3(a1[0], a1[1], a1[2]), V3(a2[0], a2[1], a2[2]),
              t[4].cast<double>()};
      const auto & fr1 = model.frames[(size_t)cn.f1];
      const auto & fr2 = model.frames[(size_t)cn.f2];
      cn.j1 = (int)fr1.parentJoint;
      cn.j2 = (int)fr2.parentJoint;
      cn.b1 = fr1.placement.rotation() * cn.a1;
      cn.b2 = fr2.placement.rotation() * cn.a2;
      cones.push_back(cn);
    }
    for (const auto & c : get<py::list>(d, "joint_limits"))
    {
      auto t = c.cast<py::tuple>();
      jlims.push_back({t[0].cast<int>(), t[1].cast<double>(), t[2].cast<double>()});
    }
    for (const auto & c : get<py::list>(d, "friction"))
    {
      auto e = c.cast<py::dict>();
      Friction f;
      f.type = get<int>(e, "type");
      f.iv = get<std::vector<int>>(e, "iv");
      f.radii = get<std::vector<double>>(e, "radii");
      f.mu_c = get<double>(e, "mu_c");
      f.mu_v = get<double>(e, "mu_v");
      f.reaction = get<int>(e, "reaction");
      f.closure = get<int>(e, "closure");
      f.b1 = get<int>(e, "b1");
      f.b2 = get<int>(e, "b2");
      f.relative = get<bool>(e, "relative");
      fric.push_back(f);
    }
    app_frames = get<std::vector<int>>(d, "app_frames");
    const auto inc = get<std::vector<std::vector<double>>>(d, "incidence");
    incidence.resize(nj, (Eigen::Index)app_frames.size());
    for (int j = 0; j < nj; ++j)
      for (size_t a = 0; a < app_frames.size(); ++a)
        incidence(j, (Eigen::Index)a) = inc[(size_t)j][a];
    pos_tol = get<double>(d, "position_tol");
    sing_cond = get<double>(d, "singular_cond");
    numeric_cond = get<double>(d, "numeric_cond");
    max_newton = get<int>(d, "max_newton");
    static const char * const constant_s[] = {
      "JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned", "JointModelRUBX",
      "JointModelRUBY", "JointModelRUBZ", "JointModelRevoluteUnboundedUnaligned", "JointModelPX", "JointModelPY",
      "JointModelPZ", "JointModelPrismaticUnaligned"};
    for (int j = 1; j < model.njoints; ++j)
    {
      const std::string sn = model.joints[(size_t)j].shortname();
      world_ok = world_ok && std::find(std::begin(constant_s), std::end(constant_s), sn) != std::end(constant_s);
    }
    jv.assign((size_t)model.njoints, 0);
    jn.assign((size_t)model.njoints, 0);
    for (int j = 1; j < model.njoints; ++j)
    {
      jv[(size_t)j] = model.joints[(size_t)j].idx_v();
      jn[(size_t)j] = model.joints[(size_t)j].nv();
    }
    support_cols.resize((size_t)model.njoints);
    for (int j = 1; j < model.njoints; ++j)
      for (const auto s : model.supports[(size_t)j])
        if (s > 0)
          for (int c = 0; c < model.joints[s].nv(); ++c)
            support_cols[(size_t)j].push_back(model.joints[s].idx_v() + c);
    // M's pattern: M_ij != 0 only when joint i supports joint j or j supports i (the
    // legs of a parallel mechanism are separate branches: M is block diagonal)
    {
      std::vector<int> dof_joint((size_t)nv, 0);
      for (int j = 1; j < model.njoints; ++j)
        for (int a = 0; a < jn[(size_t)j]; ++a)
          dof_joint[(size_t)(jv[(size_t)j] + a)] = j;
      const auto supports = [&](int i, int j) { // dof i in the support of dof j's joint
        const auto & sc = support_cols[(size_t)dof_joint[(size_t)j]];
        return std::find(sc.begin(), sc.end(), i) != sc.end();
      };
      m_rows.assign((size_t)nv, {});
      for (int j = 0; j < nv; ++j)
        for (int i = 0; i < nv; ++i)
          if (supports(i, j) || supports(j, i))
            m_rows[(size_t)j].push_back(i);
    }
    // K's pattern: a closure or task row has entries in the columns supporting its frames
    std::vector<std::vector<char>> S((size_t)nv, std::vector<char>((size_t)nv, 0));
    const auto mark = [&](int r, int fid) {
      for (int c : support_cols[(size_t)model.frames[(size_t)fid].parentJoint])
        S[(size_t)r][(size_t)c] = 1;
    };
    for (const auto & c : closures)
      for (size_t i = 0; i < c.axes.size(); ++i)
      {
        mark(c.row0 + (int)i, c.f1);
        mark(c.row0 + (int)i, c.f2);
      }
    for (int i = 0; i < nt; ++i)
      if (!coord_v.empty())
        S[(size_t)(nc + i)][(size_t)coord_v[(size_t)i]] = 1;
      else
        mark(nc + i, ref_frame);
    kform = BlockForm(S);
    // the kinematics pass for revolute and prismatic joints of constant axis; their axes
    // from Pinocchio's own joint Jacobian at the neutral configuration (S = oMi^-1 J_i)
    static const char * const kin_s[] = {"JointModelRX", "JointModelRY", "JointModelRZ",
                                         "JointModelRevoluteUnaligned", "JointModelPX", "JointModelPY",
                                         "JointModelPZ"};
    bool kin_ok = true;
    for (int j = 1; j < model.njoints; ++j)
    {
      const std::string sn = model.joints[(size_t)j].shortname();
      kin_ok = kin_ok && std::find(std::begin(kin_s), std::end(kin_s), sn) != std::end(kin_s);
    }
    if (kin_ok)
    {
      Data d0(model);
      pin::computeJointJacobians(model, d0, pin::neutral(model));
      kin.resize((size_t)model.njoints);
      for (int j = 1; j < model.njoints; ++j)
      {
        KinJoint & kj = kin[(size_t)j];
        const std::string sn = model.joints[(size_t)j].shortname();
        kj.type = sn.find("JointModelR") == 0 ? 1 : 2;
        kj.iq = model.joints[(size_t)j].idx_q();
        kj.iv = model.joints[(size_t)j].idx_v();
        kj.parent = (int)model.parents[(size_t)j];
        kj.R = model.jointPlacements[(size_t)j].rotation();
        kj.p = model.jointPlacements[(size_t)j].translation();
        kj.rot_id = kj.R == M3::Identity();
        kj.pos_zero = kj.p == V3::Zero();
        const pin::Motion S = d0.oMi[(size_t)j].actInv(pin::Motion(V6(d0.J.col(kj.iv))));
        kj.a = kj.type == 1 ? V3(S.angular()) : V3(S.linear());
        const char last = sn.back();
        kj.axis = last == 'X' ? 0 : last == 'Y' ? 1 : last == 'Z' ? 2 : -1;
        if (kj.axis >= 0)
          kj.a = V3::Unit(kj.axis);
      }
    }
  }

  // data.oMi and data.J (world, at the origin) at w.q: what computeJointJacobians leaves
  // there, by the product of the placements with each joint's rotation about (or shift
  // along) its axis. Pinocchio's generic joint dispatch cost 4000 instructions per
  // evaluation of the 3UPS/UP, two fifths of a Newton step; this pass costs a third of that.
  // Other joint types (and pinocchio_passes) keep Pinocchio's.
  void Core::joint_jacobians(Work & w) const
  {
    Data & data = w.data;
    if (kin.empty() || w.pinocchio_kinematics)
    {
      pin::computeJointJacobians(model, data, w.q);
      return;
    }
    for (size_t i = 1; i < kin.size(); ++i)
    {
      const KinJoint & kj = kin[i];
      const SE3 & oMp = data.oMi[(size_t)kj.parent];
      M3 Ar;
      if (!kj.rot_id)
        Ar.noalias() = oMp.rotation() * kj.R;
      const M3 & A = kj.rot_id ? oMp.rotation() : Ar; // the joint frame at q = 0
      const V3 p = kj.pos_zero ? V3(oMp.translation()) : V3(oMp.rotation() * kj.p + oMp.translation());
      SE3 & oMi = data.oMi[i];
      auto col = data.J.col(kj.iv);
      const double qi = w.q[kj.iq];
      if (kj.type == 1)
      {
        const double c = std::cos(qi), sn = std::sin(qi);
        M3 & R = oMi.rotation();
        switch (kj.axis)
        {
        case 0:
          R.col(0) = A.col(0);
          R.col(1) = c * A.col(1) + sn * A.col(2);
          R.col(2) = c * A.col(2) - sn * A.col(1);
          break;
        case 1:
          R.col(0) = c * A.col(0) - sn * A.col(2);
          R.col(1) = A.col(1);
          R.col(2) = sn * A.col(0) + c * A.col(2);
          break;
        case 2:
          R.col(0) = c * A.col(0) + sn * A.col(1);
          R.col(1) = c * A.col(1) - sn * A.col(0);
          R.col(2) = A.col(2);
          break;
        default: // Rodrigues: c 1 + s [a]x + (1 - c) a a^T
        {
          M3 Rj = c * M3::Identity() + (1.0 - c) * kj.a * kj.a.transpose();
          Rj(0, 1) -= sn * kj.a[2];
          Rj(1, 0) += sn * kj.a[2];
          Rj(0, 2) += sn * kj.a[1];
          Rj(2, 0) -= sn * kj.a[1];
          Rj(1, 2) -= sn * kj.a[0];
          Rj(2, 1) += sn * kj.a[0];
          R.noalias() = A * Rj;
        }
        }
        oMi.translation() = p;
        const V3 wv = A * kj.a;
        col.head<3>() = cross(p, wv);
        col.tail<3>() = wv;
      }
      else
      {
        const V3 t = A * kj.a;
        oMi.rotation() = A;
        oMi.translation() = p + t * qi;
        col.head<3>() = t;
        col.tail<3>().setZero();
      }
    }
  }

  // ------------------------------------------------------------------ kinematics
  // kinematics._residual_and_jacobian: r = [c(q); t(q) - x], K = [J_c; J_t] (world).
  void Core::residual_and_jacobian(Work & w, const Vec & x) const
  {
    Data & data = w.data;
    joint_jacobians(w);
    w.K.setZero();
    for (const auto & c : closures)
    {
      if (!c.six) // point closure: translations and linear rows only
      {
        const V3 p1 = frame_point(data, c.f1), p2 = frame_point(data, c.f2);
        for (size_t i = 0; i < c.axes.size(); ++i)
          w.r[c.row0 + (int)i] = p1[c.axes[i]] - p2[c.axes[i]];
        add_point_rows(data, c.f1, p1, c.axes, c.row0, 1.0, w.K);
        add_point_rows(data, c.f2, p2, c.axes, c.row0, -1.0, w.K);
        continue;
      }
      const SE3 p1 = oMf(data, c.f1), p2 = oMf(data, c.f2);
      frame_jacobian(data, c.f1, w.Jf1);
      frame_jacobian(data, c.f2, w.Jf2);
      V6 res;
      res.head<3>() = p1.translation() - p2.translation();
      if (c.six)
        res.tail<3>() = p2.rotation() * pin::log3(M3(p2.rotation().transpose() * p1.rotation()));
      for (size_t i = 0; i < c.axes.size(); ++i)
      {
        const int ax = c.axes[i];
        w.r[c.row0 + (int)i] = res[ax];
        w.K.row(c.row0 + (int)i) = w.Jf1.row(ax) - w.Jf2.row(ax);
      }
    }
    if (!coord_v.empty())
    {
      for (int i = 0; i < nt; ++i)
      {
        w.r[nc + i] = w.q[coord_v[(size_t)i]] - x[i];
        w.K(nc + i, coord_v[(size_t)i]) = 1.0;
      }
    }
    else
    {
      const V3 pr = frame_point(data, ref_frame);
      for (int i = 0; i < nt; ++i)
        w.r[nc + i] = pr[ref_axes[(size_t)i]] - x[i];
      add_point_rows(data, ref_frame, pr, ref_axes, nc, 1.0, w.K);
    }
  }

  // kinematics._newton. Returns OK or ASSEMBLY; w.q, w.r, w.K and data.J/oMi at the solution.
  int Core::newton(Work & w, const Vec & x, int & iters, double & err) const
  {
    err = NaN;
    for (int it = 0; it < max_newton; ++it)
    {
      residual_and_jacobian(w, x);
      err = max_abs(w.r);
      if (err < pos_tol)
      {
        iters = it;
        return OK;
      }
      if (w.luN.factor(w.K))
      {
        w.dq = w.r;
        w.luN.solve_in_place(w.dq);
      }
      else // a singular iterate says nothing about the target: least squares
        w.dq = Eigen::JacobiSVD<Mat>(w.K, Eigen::ComputeThinU | Eigen::ComputeThinV).solve(w.r);
      // damped step: the tree can flip branches on a full step far from the solution
      const double step = max_abs(w.dq);
      if (step > 0.5)
        w.tmp_v = -w.dq * (0.5 / step);
      else
        w.tmp_v = -w.dq;
      integrate(w.q, w.tmp_v, w.qn);
      w.q = w.qn;
    }
    iters = max_newton;
    return ASSEMBLY;
  }

  // kinematics._drift: [Jdot_c qdot; Jdot_t qdot] at qddot = 0, from the accelerations
  // data.v, data.a of a pass at (q, qdot, qddot = 0) (computeAllTerms).
  void Core::drift(Work & w) const
  {
    // from the bodies' world spatial velocities and accelerations w.ov, w.oa (world_pass
    // or pinocchio_passes): each frame's classical acceleration is a few cross products
    for (const auto & c : closures)
    {
      V6 dd;
      dd.head<3>() = point_acceleration(w, c.f1) - point_acceleration(w, c.f2);
      dd.tail<3>() = w.oa[model.frames[(size_t)c.f1].parentJoint].angular()
                     - w.oa[model.frames[(size_t)c.f2].parentJoint].angular();
      for (size_t i = 0; i < c.axes.size(); ++i)
        w.drift[c.row0 + (int)i] = dd[c.axes[i]];
    }
    if (!coord_v.empty())
      w.drift.tail(nt).setZero();
    else
    {
      const V3 a = point_acceleration(w, ref_frame);
      for (int i = 0; i < nt; ++i)
        w.drift[nc + i] = a[ref_axes[(size_t)i]];
    }
  }

  // Classical acceleration (world axes) of a frame's origin p from its body's world
  // spatial velocity (v, w) and acceleration (a, alpha) at the world origin:
  // a_p = a + alpha x p + w x (v + w x p).
  V3 Core::point_acceleration(const Work & w, int fid) const
  {
    const auto j = model.frames[(size_t)fid].parentJoint;
    if (j == 0)
      return V3::Zero();
    const V3 p = frame_point(w.data, fid);
    const pin::Motion & v = w.ov[j];
    const pin::Motion & a = w.oa[j];
    const V3 om = v.angular();
    const V3 vp = v.linear() + cross(om, p);
    return a.linear() + cross(V3(a.angular()), p) + cross(om, vp);
  }

  // ------------------------------------------------------------------ dynamics
  // Everything velocity- and mass-dependent at (q, qdot, qddot = 0) in one pass over the
  // Newton solution's placements oMi and joint Jacobians data.J (world frame, at the
  // world origin), for trees whose joints have a motion subspace constant in their frame
  // (revolute, prismatic: no bias c_J): the bodies' spatial velocities and accelerations
  // ov_i = ov_p + J_i qdot_i, oa_i = oa_p + ov_i x J_i qdot_i; the subtree wrenches of
  // f_i = oI_i oa_i + ov_i x* (oI_i ov_i) summed without frame changes and C qdot = J^T f
  // (the RNEA without gravity); the composite inertias oYcrb_i, M_ji = J_j^T oYcrb_i J_i
  // for j supporting i (the world-convention CRBA) and g = J^T oYcrb_i (-gravity).
  // Pinocchio's rnea and crba compute the same with Pinocchio's spatial algebra used here,
  // but each recomputes the forward kinematics the Newton solve has just done (a fifth
  // of a state); pinocchio_passes() is that path, for other joint types.
  void Core::world_pass(Work & w) const
  {
    const Data & data = w.data;
    const size_t n = (size_t)model.njoints;
    w.ov[0].setZero();
    w.oa[0].setZero();
    for (size_t i = 1; i < n; ++i)
    {
      const pin::Motion mj = joint_motion(data, i, w.qdot);
      const size_t p = (size_t)model.parents[i];
      w.ov[i] = w.ov[p] + mj;
      w.oa[i] = w.oa[p] + w.ov[i].cross(mj);
      w.oY[i] = WorldInertia::of(data.oMi[i], model.inertias[i]);
      const pin::Force h = w.oY[i] * w.ov[i];
      w.of[i] = w.oY[i] * w.oa[i] + w.ov[i].cross(h);
    }
    w.M.setZero(nv, nv);
    const V3 ag = -model.gravity.linear(); // gravity as a base acceleration
    for (size_t i = n - 1; i > 0; --i) // children first: oY[i], of[i] are subtree totals here
    {
      const int iv = jv[i], nvj = jn[i];
      const WorldInertia & Yi = w.oY[i];
      V6 fg; // Y_i (a_g, 0) = (m a_g, h x a_g)
      fg.head<3>() = Yi.m * ag;
      fg.tail<3>() = Yi.h.cross(ag);
      const V6 fv = w.of[i].toVector();
      for (int a = 0; a < nvj; ++a)
      {
        const auto Ja = data.J.col(iv + a);
        w.nle[iv + a] = Ja.dot(fv);
        w.gq[iv + a] = Ja.dot(fg);
        const V6 Fa = (Yi * pin::Motion(V6(Ja))).toVector(); // column of the centroidal map
        for (int c : support_cols[i])
        {
          const double mc = data.J.col(c).dot(Fa);
          w.M(c, iv + a) = mc;
          w.M(iv + a, c) = mc;
        }
      }
      const size_t p = (size_t)model.parents[i];
      if (p > 0)
      {
        w.oY[p] += w.oY[i];
        w.of[p] += w.of[i];
      }
    }
    w.M.diagonal() += model.armature;
  }

  // The same quantities by Pinocchio's own passes: an RNEA without gravity at qddot = 0
  // (without gravity a_gf is the acceleration) and the world-convention CRBA.
  void Core::pinocchio_passes(Work & w) const
  {
    Data & data = w.data;
    pin::rnea(model0, data, w.q, w.qdot, w.zero);
    w.nle = data.tau; // C qdot
    for (int i = 1; i < model.njoints; ++i)
    {
      const SE3 & oMi = data.oMi[(size_t)i];
      w.ov[(size_t)i] = oMi.act(data.v[(size_t)i]);
      w.oa[(size_t)i] = oMi.act(data.a_gf[(size_t)i]);
      w.of[(size_t)i] = oMi.act(data.f[(size_t)i]);
    }
    pin::crba(model, data, w.q, pin::Convention::WORLD);
    for (int i = 1; i < model.njoints; ++i)
      w.oY[(size_t)i] = WorldInertia::of(SE3::Identity(), data.oYcrb[(size_t)i]);
    w.M = data.M;
    for (int j = 0; j < nv; ++j) // the CRBA fills the upper triangle
      for (int i = j + 1; i < nv; ++i)
        w.M(i, j) = w.M(j, i);
    w.gq = -data.Ag.topRows<3>().transpose().lazyProduct(model.gravity.linear());
  }

  // The wrench each joint transmits to its subtree at (q, qdot, qddot), world axes, about
  // the joint origin (what rnea with gravity leaves in data.f, rotated): the wrenches of
  // the RNEA at qddot = 0 without gravity plus, by linearity, the parts of qddot and
  // gravity. Body b of the subtree of joint i moves with A_b = sum_{j <= b} J_j qddot_j
  // (world, at the origin) and gravity acts as the base acceleration a_g = -g, so these
  // parts are oYcrb_i (A_i + a_g) + sum_{j in subtree(i), j != i} oYcrb_j J_j qddot_j,
  // with the composite inertias oYcrb (world_pass, or the world-convention CRBA).
  void Core::tree_wrenches(Work & w, bool gravity) const
  {
    const Data & data = w.data;
    const size_t n = (size_t)model.njoints;
    w.Aq[0].setZero();
    if (gravity)
      w.Aq[0].linear(-model.gravity.linear());
    for (size_t i = 1; i < n; ++i)
    {
      const pin::Motion m = joint_motion(data, i, w.qddot);
      w.Aq[i] = w.Aq[(size_t)model.parents[i]] + m;
      w.Own[i] = w.oY[i] * m;
      w.Sq[i].setZero();
    }
    for (size_t i = n - 1; i > 0; --i)
    {
      const size_t p = (size_t)model.parents[i];
      if (p > 0)
        w.Sq[p] += w.Sq[i] + w.Own[i];
    }
    for (int j = 0; j < nj; ++j)
    {
      const size_t i = (size_t)j + 1;
      const pin::Force f = w.of[i] + w.oY[i] * w.Aq[i] + w.Sq[i]; // about the world origin
      w.O[(size_t)j] = data.oMi[i].translation();
      w.F0[(size_t)j] = f.linear();
      w.M0[(size_t)j] = f.angular() - cross(w.O[(size_t)j], f.linear());
    }
  }

  // Dynamics._internal_wrenches: joint reactions = tree wrenches minus the applied
  // forces of the subtree (closure forces, spherical-friction couples, wrench).
  void Core::internal_wrenches(Work & w, const double * lam, const Options & o) const
  {
    const size_t n_app = app_frames.size();
    for (size_t a = 0; a < n_app; ++a)
    {
      w.Wf[a].setZero();
      w.Wc[a].setZero();
    }
    for (size_t k = 0; k < closures.size(); ++k)
    {
      const auto & c = closures[k];
      for (size_t i = 0; i < c.axes.size(); ++i)
      {
        const int ax = c.axes[i];
        const double l = lam[c.row0 + (int)i];
        (ax < 3 ? w.Wf[2 * k] : w.Wc[2 * k])[ax % 3] = l;
        (ax < 3 ? w.Wf[2 * k + 1] : w.Wc[2 * k + 1])[ax % 3] = -l;
      }
    }
    if (w.has_wk)
    {
      w.Wf[n_app - 1] = w.wk.head<3>();
      w.Wc[n_app - 1] = w.wk.tail<3>();
    }
    for (size_t k = 0; k < closures.size(); ++k)
      if (w.sph_set[k])
      {
        w.Wc[2 * k] += w.sph[k];
        w.Wc[2 * k + 1] -= w.sph[k];
      }
    for (size_t a = 0; a < n_app; ++a) // moment about the world origin of each application
      w.PF[a] = cross(w.P[a], w.Wf[a]) + w.Wc[a];
    for (int j = 0; j < nj; ++j)
    {
      V3 Fs = V3::Zero(), Ms = V3::Zero();
      for (size_t a = 0; a < n_app; ++a)
      {
        const double e = incidence(j, (Eigen::Index)a);
        if (e != 0.0) // incidence is 0/1: skipping zeros changes no bit
        {
          Fs += e * w.Wf[a];
          Ms += e * w.PF[a];
        }
      }
      w.Fj[(size_t)j] = w.F0[(size_t)j] - Fs;
      w.Mj[(size_t)j] = w.M0[(size_t)j] - (Ms - cross(w.O[(size_t)j], Fs));
    }
  }

  // Dynamics._friction: generalised friction (Eqs. 28-30) and spherical couples.
  void Core::friction_terms(Work & w, const double * lam, const Options & o, Vec & tau) const
  {
    tau.setZero();
    std::fill(w.sph_set.begin(), w.sph_set.end(), 0);
    for (size_t e = 0; e < fric.size(); ++e)
    {
      const Friction & el = fric[e];
      if (el.type == REVOLUTE_PAIR)
      {
        Eigen::Vector2d wv(w.qdot[el.iv[0]], w.qdot[el.iv[1]]);
        const double reaction = w.Fj[(size_t)el.reaction].norm();
        const Eigen::Vector2d R(el.radii[0], el.radii[1]);
        const Eigen::Vector2d dir = unit(wv, o.smooth, o.zero_rate);
        Eigen::Vector2d mom;
        for (int i = 0; i < 2; ++i)
          mom[i] = R[i] * (el.mu_v * R[i] * wv[i] + el.mu_c * reaction * dir[i]); // Eq. (28)
        tau[el.iv[0]] -= mom[0];
        tau[el.iv[1]] -= mom[1];
        w.power[e] = -mom.dot(wv);
      }
      else if (el.type == SPHERICAL)
      {
        const size_t k = (size_t)el.closure;
        const Closure & c = closures[k];
        const Mat3x & J1 = w.sJ1[e];
        const Mat3x & Jd = w.sJd[e];
        V3 wr, w1;
        wr = Jd.lazyProduct(w.qdot);
        w1 = J1.lazyProduct(w.qdot);
        const V3 w_world = el.relative ? wr : w1;
        const M3 & R1 = w.sR1[e];
        const V3 wl = R1.transpose() * w_world; // components on the link1 axes
        V6 full = V6::Zero();
        for (size_t i = 0; i < c.axes.size(); ++i)
          full[c.axes[i]] = lam[c.row0 + (int)i];
        const double reaction = full.head<3>().norm();
        const V3 dir = unit(wl, o.smooth, o.zero_rate);
        V3 mom_l;
        for (int i = 0; i < 3; ++i)
          mom_l[i] = -el.radii[(size_t)i] * (el.mu_v * el.radii[(size_t)i] * wl[i] + el.mu_c * reaction * dir[i]); // Eq. (29)
        const V3 mom = R1 * mom_l; // couple on link1 (world); link2 gets -mom
        tau += Jd.transpose().lazyProduct(mom);
        w.sph[k] = mom;
        w.sph_set[k] = 1;
        w.power[e] = mom.dot(wr);
      }
      else // ball screw, Eq. (30)
      {
        const int iv = el.iv[0];
        const V3 & ax = w.pe[e];
        const V3 & f = w.Fj[(size_t)el.reaction];
        const double normal = (f - f.dot(ax) * ax).norm();
        const double rate = w.qdot[iv];
        double sgn;
        if (o.smooth > 0)
          sgn = rate / std::sqrt(rate * rate + o.smooth * o.smooth);
        else
          sgn = std::abs(rate) > o.zero_rate ? (rate > 0 ? 1.0 : (rate < 0 ? -1.0 : 0.0)) : 0.0;
        const double ff = el.mu_v * rate + el.mu_c * normal * sgn;
        tau[iv] -= ff;
        w.power[e] = -ff * rate;
      }
    }
  }

  void Core::nan_row(const Options & o, const Out & out, size_t k) const
  {
    auto fill = [](double * p, size_t k, size_t n) {
      if (p)
        std::fill(p + k * n, p + (k + 1) * n, NaN);
    };
    const size_t nvs = (size_t)nv, nts = (size_t)nt, njs = (size_t)nj;
    fill(out.q, k, nvs);
    fill(out.qdot, k, nvs);
    fill(out.qddot, k, nvs);
    fill(out.gamma, k, nvs);
    fill(out.G, k, nvs * nts);
    fill(out.J, k, nts * nts);
    fill(out.cond_K, k, 1);
    fill(out.residual, k, 1);
    fill(out.F, k, (size_t)na);
    fill(out.lam, k, (size_t)nc);
    fill(out.tau_f, k, nvs);
    fill(out.jforce, k, njs * 3);
    fill(out.jmoment, k, njs * 3);
    fill(out.fric_change, k, 1);
    fill(out.power, k, fric.size());
    fill(out.M_red, k, nts * nts);
    fill(out.M_CI, k, nts * nts);
    fill(out.A_task, k, nts * nts);
    fill(out.h, k, nts);
    fill(out.g, k, nts);
    fill(out.lam_ci, k, nts);
    fill(out.MCI, k, nts);
    fill(out.ang_J, k, o.ang_frames.size() * 3 * nts);
    fill(out.ang_a, k, o.ang_frames.size() * 3);
    fill(out.pt_J, k, o.pt_frames.size() * 3 * nts);
    fill(out.pt_a, k, o.pt_frames.size() * 3);
    fill(out.rot, k, o.rot_frames.size() * 9);
    fill(out.sol_M, k, nts * nvs);
    fill(out.sol_C, k, nvs);
    fill(out.sol_G, k, nvs);
    fill(out.sol_nof, k, nvs);
    if (out.newton)
      out.newton[k] = -1;
    if (out.fric_it)
      out.fric_it[k] = -1;
  }

  // One state: solve_state + kinematics + inverse + reduced (+ term split).
  int32_t Core::solve_one(Work & w, const double * xp, const double * xdp, const double * xddp,
                          const Options & o, const Out & out, size_t k, int32_t & detail, double & value) const
  {
    Data & data = w.data;
    w.x = CMapVec(xp, nt);
    w.xd = CMapVec(xdp, nt);
    w.xdd = CMapVec(xddp, nt);
    const Vec & x = w.x;
    w.has_wk = o.has_wrench || o.wrenches != nullptr;
    w.wk = o.wrenches ? V6(Eigen::Map<const V6>(o.wrenches + 6 * k)) : o.wrench;

    // ---- start of Newton (compare.models.reference_batch's rule for "path")
    bool predicted = false;
    const bool path = o.warm == 0 || o.warm == 3;
    if (path && w.has_prev && max_abs(x - w.prev_x) < o.near)
    {
      w.dx = x - w.prev_x;
      mul(w.prev_G, w.dx, w.tmp_v); // first order: q + G dx
      const double dd = w.has_prev2 ? w.prev_dx.squaredNorm() : 0.0;
      if (o.predictor >= 2 && dd > 0.0)
      {
        // second order along the path: the change of G over the previous step gives the
        // curvature term 1/2 H[dx, dx] ~ 1/2 c (G_1 - G_0) dx, c = dx . dx_0 / |dx_0|^2
        const double c = 0.5 * w.dx.dot(w.prev_dx) / dd;
        w.GJ.noalias() = w.prev_G - w.prev_G0; // scratch (nv x nt)
        mul(w.GJ, w.dx, w.tmp_v, true, c);
      }
      integrate(w.prev_q, w.tmp_v, w.qn);
      w.q = w.qn;
      predicted = true;
    }
    else if (o.warm == 3 && !w.cache_x.empty())
    {
      // random states: first-order prediction from the nearest state solved so far
      size_t best = 0;
      double bd = Inf;
      for (size_t i = 0; i < w.cache_x.size(); ++i)
      {
        const double * ci = w.cache_x[i].data();
        double d = 0.0;
        for (int a = 0; a < nt; ++a)
          d += (x[a] - ci[a]) * (x[a] - ci[a]);
        if (d < bd)
        {
          bd = d;
          best = i;
        }
      }
      w.dx = x - w.cache_x[best];
      mul(w.cache_G[best], w.dx, w.tmp_v);
      integrate(w.cache_q[best], w.tmp_v, w.qn);
      w.q = w.qn;
    }
    else if (o.warm != 2 && w.has_prev)
      w.q = w.prev_q;
    else
      w.q = q_home;

    int iters = 0;
    double err = NaN;
    if (newton(w, x, iters, err) != OK)
    {
      value = err;
      return ASSEMBLY;
    }
    if (out.newton)
      out.newton[k] = iters;

    // ---- limits (kinematics.check_limits), placements at the solution
    if (o.check)
    {
      for (size_t i = 0; i < cones.size(); ++i)
      {
        const Cone & cn = cones[i];
        const V3 a1 = data.oMi[(size_t)cn.j1].rotation() * cn.b1;
        const V3 a2 = data.oMi[(size_t)cn.j2].rotation() * cn.b2;
        const double cs = a1.dot(a2);
        if (cs < cn.cos_max)
        {
          detail = (int32_t)i;
          value = std::acos(std::max(-1.0, std::min(1.0, cs)));
          return CONE_LIMIT;
        }
      }
      for (size_t i = 0; i < jlims.size(); ++i)
      {
        const double qi = w.q[jlims[i].iv];
        if (!(jlims[i].lo <= qi && qi <= jlims[i].hi))
        {
          detail = (int32_t)i;
          value = qi;
          return JOINT_LIMIT;
        }
      }
      for (int i = 0; i < nq; ++i)
        if (w.q[i] < q_lower[i] || w.q[i] > q_upper[i])
        {
          detail = i;
          value = w.q[i];
          return URDF_LIMIT;
        }
    }

    // ---- G, J and their conditioning
    const double cond = cond1(w.K, w.luK, w.Kinv);
    if (!(cond < numeric_cond))
    {
      value = cond;
      return SINGULAR_K;
    }
    w.G = w.Kinv.rightCols(nt);
    for (int i = 0; i < nt; ++i)
      w.J.row(i) = w.G.row(act_v[(size_t)i]);
    const double cj = cond1(w.J, w.luJ, w.Jinv);
    if (!(cj < sing_cond))
    {
      value = cj;
      return SINGULAR_J;
    }

    // ---- everything that needs data.J at q, before the velocity passes
    if (w.has_wk)
    {
      frame_jacobian(data, ref_frame, w.Jf1);
      w.Jref = w.Jf1;
    }
    for (size_t e = 0; o.friction && e < fric.size(); ++e) // read by friction_terms only
    {
      const Friction & el = fric[e];
      if (el.type == SPHERICAL)
      {
        angular_rows(data, el.b1, w.sJ1[e]);
        angular_rows(data, el.b2, w.sJd[e]);
        w.sJd[e] = w.sJ1[e] - w.sJd[e];
        w.sR1[e] = frame_rotation(data, el.b1);
      }
      else if (el.type == PRISMATIC)
        w.pe[e] = data.J.col(el.iv[0]).head<3>();
    }
    for (size_t a = 0; a < app_frames.size(); ++a)
      w.P[a] = frame_point(data, app_frames[a]);
    const size_t nts = (size_t)nt, nvs = (size_t)nv;
    const size_t nang = o.ang_frames.size(), npt = o.pt_frames.size();
    // J_omega G (angular frames) and J_p G (point frames), (3 x nt) row-major, for every
    // body at once: Phi_j = Phi_parent + J_c G_c over joint j's own columns c (6 x nt,
    // world, at the origin); a frame on body j reads Phi_j's angular rows, or its linear
    // rows plus the angular ones x p at the frame's point p
    w.kp.resize(nang + npt);
    const double * Gp = w.G.data();
    const size_t blk = 6 * nts;
    if (nang + npt > 0)
    {
      w.Phi.resize((size_t)model.njoints * blk);
      std::fill(w.Phi.begin(), w.Phi.begin() + (std::ptrdiff_t)blk, 0.0);
      for (int j = 1; j < model.njoints; ++j)
      {
        double * P = w.Phi.data() + (size_t)j * blk;
        const double * Pp = w.Phi.data() + (size_t)model.parents[(size_t)j] * blk;
        std::copy(Pp, Pp + blk, P);
        for (int c = jv[(size_t)j]; c < jv[(size_t)j] + jn[(size_t)j]; ++c)
        {
          const double * Jc = data.J.col(c).data();
          for (size_t t = 0; t < nts; ++t)
          {
            const double g = Gp[(size_t)c + t * nvs];
            for (size_t r = 0; r < 6; ++r)
              P[t * 6 + r] += Jc[r] * g;
          }
        }
      }
    }
    for (size_t i = 0; i < nang + npt; ++i)
    {
      const bool ang = i < nang;
      const int fid = ang ? o.ang_frames[i] : o.pt_frames[i - nang];
      const V3 pf = ang ? V3::Zero() : frame_point(data, fid);
      w.kp[i] = pf;
      double * dst = ang ? out.ang_J + (k * nang + i) * 3 * nts : out.pt_J + (k * npt + i - nang) * 3 * nts;
      const double * P = w.Phi.data() + (size_t)model.frames[(size_t)fid].parentJoint * blk;
      for (size_t t = 0; t < nts; ++t)
      {
        const double * c = P + t * 6; // (v, w) of task coordinate t
        if (ang)
          for (size_t r = 0; r < 3; ++r)
            dst[r * nts + t] = c[3 + r];
        else
        {
          dst[t] = c[0] + (c[4] * pf[2] - c[5] * pf[1]);
          dst[nts + t] = c[1] + (c[5] * pf[0] - c[3] * pf[2]);
          dst[2 * nts + t] = c[2] + (c[3] * pf[1] - c[4] * pf[0]);
        }
      }
    }
    for (size_t i = 0; i < o.rot_frames.size(); ++i)
      MapRow(out.rot + (k * o.rot_frames.size() + i) * 9, 3, 3) = frame_rotation(data, o.rot_frames[i]);

    // ---- rates and accelerations
    mul(w.G, w.xd, w.qdot);
    if (world_ok && !o.pinocchio_passes)
      world_pass(w);
    else
      pinocchio_passes(w);
    drift(w);
    mul(w.Kinv, w.drift, w.gamma, false, -1.0);
    w.qddot = w.gamma;
    mul(w.G, w.xdd, w.qddot, true);
    // frame accelerations at qddot = gamma (vdot_A = 0): the qddot = 0 ones plus J gamma,
    // the body motions J gamma summed down the tree as Phi above
    if (nang + npt > 0)
    {
      w.Gam.resize((size_t)model.njoints);
      w.Gam[0].setZero();
      for (int j = 1; j < model.njoints; ++j)
        w.Gam[(size_t)j] = w.Gam[(size_t)model.parents[(size_t)j]] + joint_motion(data, (size_t)j, w.gamma).toVector();
    }
    for (size_t i = 0; i < nang + npt; ++i)
    {
      const bool ang = i < nang;
      const int fid = ang ? o.ang_frames[i] : o.pt_frames[i - nang];
      const auto j = model.frames[(size_t)fid].parentJoint;
      const V6 & g = w.Gam[j];
      const V3 gw = g.tail<3>();
      if (ang)
        MapVec(out.ang_a + (k * nang + i) * 3, 3) = (j == 0 ? V3::Zero() : V3(w.oa[j].angular())) + gw;
      else
        MapVec(out.pt_a + (k * npt + i - nang) * 3, 3) = point_acceleration(w, fid)
                                                         + (V3(g.head<3>()) + cross(gw, w.kp[i]));
    }

    // ---- inverse dynamics: A [F; lambda] = rnea - tau_f - J_ref^T w, A = [S^T J_c^T]
    // A^-1 from K^-1 = [K_c | G] and J^-1 instead of a third inversion: J_c G = 0,
    // J_c K_c = I and J = S G give A^-T = [G J^-1 | K_c - G J^-1 (S K_c)]
    mul(w.G, w.Jinv, w.GJ);
    for (int i = 0; i < na; ++i)
      w.SKc.row(i) = w.Kinv.row(act_v[(size_t)i]).head(nc);
    w.X2 = w.Kinv.leftCols(nc);
    gemm(w.GJ.data(), w.SKc.data(), w.X2.data(), nv, na, nc, nv, na, nv, true, -1.0);
    w.Ainv.topRows(na) = w.GJ.transpose();
    w.Ainv.bottomRows(nc) = w.X2.transpose();
    double normA = 1.0; // columns of S: a single 1; columns of J_c^T: rows of J_c
    for (int r = 0; r < nc; ++r)
    {
      double sr = 0.0;
      for (int j = 0; j < nv; ++j)
        sr += std::abs(w.K(r, j));
      normA = std::isnan(sr) ? NaN : std::max(normA, sr);
    }
    const double condA = normA * norm1(w.Ainv);
    if (!(condA < numeric_cond))
    {
      value = condA;
      return SINGULAR_A;
    }
    // the RNEA at qddot and with gravity by linearity: C qdot + g + M qddot
    w.b0 = w.nle;
    if (o.gravity)
      w.b0 += w.gq;
    mul_M(w.M, w.qddot.data(), w.b0.data(), true);
    w.b0raw = w.b0;
    if (w.has_wk)
      w.b0 -= w.Jref.transpose().lazyProduct(w.wk);
    if (o.tau_extra)
      w.b0 -= CMapVec(o.tau_extra + k * (size_t)nv, nv);
    for (size_t j = 0; j < o.spring_k.size(); ++j) // joint springs and dampers, forces of the state
      w.b0[(int)j] += o.spring_k[j] * (w.q[(int)j] - o.spring_ref[j]) + o.damping[j] * w.qdot[(int)j];
    tree_wrenches(w, o.gravity);
    mul(w.Ainv, w.b0, w.sol);
    if (out.sol_nof)
      MapVec(out.sol_nof + k * nvs, nv) = w.sol;
    w.tau_f.setZero();
    std::fill(w.sph_set.begin(), w.sph_set.end(), 0);
    std::fill(w.power.begin(), w.power.end(), 0.0);
    internal_wrenches(w, w.sol.data() + na, o);
    int it = 0;
    double change = 0.0;
    if (o.friction && !fric.empty())
    {
      bool converged = false;
      for (it = 1; it <= o.fmax; ++it)
      {
        friction_terms(w, w.sol.data() + na, o, w.tau_f);
        w.tmp_v = w.b0 - w.tau_f;
        mul(w.Ainv, w.tmp_v, w.sol_new);
        change = max_abs(w.sol_new.head(na) - w.sol.head(na)) / std::max(1.0, max_abs(w.sol_new.head(na)));
        w.sol = w.sol_new;
        internal_wrenches(w, w.sol.data() + na, o);
        if (change <= o.ftol)
        {
          friction_terms(w, w.sol.data() + na, o, w.tau_f);
          converged = true;
          break;
        }
      }
      if (!converged)
      {
        value = change;
        return FRICTION_DIVERGED;
      }
    }

    // ---- reduced terms (Dynamics.reduced, ReducedTerms.build)
    if (o.reduced || o.decompose)
    {
      w.MG.resize(nv, nt);
      for (int t = 0; t < nt; ++t)
        mul_M(w.M, w.G.col(t).data(), w.MG.col(t).data(), false);
      // M gamma + c (velocity products, no gravity) by linearity of the RNEA above,
      // rnea = M G xddot + (M gamma + c) + g. The Python reference's c = rnea(q, qdot, 0)
      // - g carries the same rounding (of the size of g)
      w.tmp_v2 = w.b0raw;
      if (o.gravity)
        w.tmp_v2 -= w.gq;
      mul(w.MG, w.xdd, w.tmp_v2, true, -1.0);
      mul_tn(w.G, w.MG, w.T1);
      w.M_red = 0.5 * (w.T1 + w.T1.transpose());
      mul_tn(w.Jinv, w.M_red, w.T2); // J^-T M_red
      mul(w.T2, w.Jinv, w.T1);
      w.M_CI = 0.5 * (w.T1 + w.T1.transpose());
      if (o.reduced)
      {
        MapRow(out.M_red + k * nts * nts, nt, nt) = w.M_red;
        MapRow(out.M_CI + k * nts * nts, nt, nt) = w.M_CI;
        MapRow(out.A_task + k * nts * nts, nt, nt) = w.T2;
        MapVec hk(out.h + k * nts, nt), gk(out.g + k * nts, nt);
        mul_tn(w.G, w.tmp_v2, hk);
        mul_tn(w.G, w.gq, gk);
        for (int i = 0; i < nt; ++i) // Eq. (33)
        {
          const double dg = std::abs(w.M_CI(i, i));
          double s = 0.0;
          for (int j = 0; j < nt; ++j)
            s += std::abs(w.M_CI(i, j));
          const double l = (s - dg) / (2.0 * dg);
          out.lam_ci[k * nts + (size_t)i] = l;
          out.MCI[k * nts + (size_t)i] = std::log1p(l);
        }
      }
      if (o.decompose) // linearity in (vdot_A, velocity products, gravity)
      {
        // (nt, nv) row-major is the column-major nv x nt matrix Ainv MG
        gemm(w.Ainv.data(), w.MG.data(), out.sol_M + k * nts * nvs, nv, nv, nt, nv, nv, nv);
        MapVec ck(out.sol_C + k * nvs, nv), gk(out.sol_G + k * nvs, nv);
        mul(w.Ainv, w.tmp_v2, ck);
        mul(w.Ainv, w.gq, gk);
      }
    }

    // ---- outputs
    MapVec(out.q + k * nvs, nv) = w.q;
    MapVec(out.qdot + k * nvs, nv) = w.qdot;
    MapVec(out.qddot + k * nvs, nv) = w.qddot;
    MapVec(out.gamma + k * nvs, nv) = w.gamma;
    MapRow(out.G + k * nvs * nts, nv, nt) = w.G;
    MapRow(out.J + k * nts * nts, nt, nt) = w.J;
    out.cond_K[k] = cond;
    out.residual[k] = max_abs(w.r.head(nc));
    MapVec(out.F + k * (size_t)na, na) = w.sol.head(na);
    MapVec(out.lam + k * (size_t)nc, nc) = w.sol.tail(nc);
    MapVec(out.tau_f + k * nvs, nv) = w.tau_f;
    for (int j = 0; j < nj; ++j)
    {
      MapVec(out.jforce + (k * (size_t)nj + (size_t)j) * 3, 3) = w.Fj[(size_t)j];
      MapVec(out.jmoment + (k * (size_t)nj + (size_t)j) * 3, 3) = w.Mj[(size_t)j];
    }
    out.fric_it[k] = it;
    out.fric_change[k] = change;
    for (size_t e = 0; e < fric.size(); ++e)
      out.power[k * fric.size() + e] = w.power[e];

    // ---- warm start of the next state
    w.has_prev2 = predicted;
    if (predicted)
    {
      w.prev_dx = w.dx;
      w.prev_G0 = w.prev_G;
    }
    w.has_prev = true;
    w.prev_q = w.q;
    w.prev_x = x;
    w.prev_G = w.G;
    if (o.warm == 3) // ring buffer of solved states for the nearest-state start
    {
      if (w.cache_x.size() < CACHE)
      {
        w.cache_x.push_back(x);
        w.cache_q.push_back(w.q);
        w.cache_G.push_back(w.G);
      }
      else
      {
        w.cache_x[w.cache_next] = x;
        w.cache_q[w.cache_next] = w.q;
        w.cache_G[w.cache_next] = w.G;
      }
      w.cache_next = (w.cache_next + 1) % CACHE;
    }
    return OK;
  }

  void Core::run(const double * X, const double * XD, const double * XDD, size_t n0, size_t n1,
                 const Options & o, const Out & out) const
  {
    Work w(model);
    w.luN.bf = w.luK.bf = kform.active && !o.dense_lu ? &kform : nullptr;
    w.pinocchio_kinematics = o.pinocchio_passes;
    w.q = q_home;
    w.r.resize(nv);
    w.dq.resize(nv);
    w.drift.resize(nv);
    w.zero = Vec::Zero(nv);
    w.tau_f = Vec::Zero(nv);
    w.qn.resize(nq);
    w.K.resize(nv, nv);
    w.J.resize(nt, nt);
    w.Ainv.resize(nv, nv);
    w.SKc.resize(na, nc);
    w.Jf1 = Mat6x::Zero(6, nv);
    w.Jf2 = Mat6x::Zero(6, nv);
    w.sJ1.assign(fric.size(), Mat3x());
    w.sJd.assign(fric.size(), Mat3x());
    w.sR1.assign(fric.size(), M3::Identity());
    w.pe.assign(fric.size(), V3::Zero());
    w.power.assign(fric.size(), 0.0);
    w.P.assign(app_frames.size(), V3::Zero());
    w.Wf.assign(app_frames.size(), V3::Zero());
    w.Wc.assign(app_frames.size(), V3::Zero());
    w.PF.assign(app_frames.size(), V3::Zero());
    w.O.assign((size_t)nj, V3::Zero());
    w.F0 = w.M0 = w.Fj = w.Mj = w.O;
    w.sph.assign(closures.size(), V3::Zero());
    w.Aq.assign((size_t)model.njoints, pin::Motion::Zero());
    w.ov = w.oa = w.Aq;
    w.of.assign((size_t)model.njoints, pin::Force::Zero());
    w.oY.assign((size_t)model.njoints, WorldInertia());
    w.nle = Vec::Zero(nv);
    w.gq = Vec::Zero(nv);
    w.M = Mat::Zero(nv, nv);
    w.Own.assign((size_t)model.njoints, pin::Force::Zero());
    w.Sq = w.Own;
    w.sph_set.assign(closures.size(), 0);
    const size_t nts = (size_t)nt;
    bool stopped = false;
    for (size_t pos = n0; pos < n1; ++pos)
    {
      const size_t k = o.order.empty() ? pos : (size_t)o.order[pos];
      if (!o.order.empty() && pos + 1 < n1)
      {
        // out of order, the next state's output rows are far from this one's: ask for their
        // cache lines now (for writing), a state's time (~8 us) before they are written,
        // instead of waiting for each line at its first write. A hint: no result changes.
        const size_t kn = (size_t)o.order[pos + 1];
        for (const auto & r : out.rows)
        {
          const uintptr_t first = (uintptr_t)(r.first + kn * r.second), last = first + r.second - 1;
          for (uintptr_t line = first & ~(uintptr_t)63; line <= last; line += 64)
            __builtin_prefetch((const void *)line, 1, 3);
        }
      }
      if (stopped)
      {
        out.status[k] = NOT_EVALUATED;
        out.detail[k] = 0;
        out.value[k] = NaN;
        nan_row(o, out, k);
        continue;
      }
      int32_t detail = 0;
      double value = NaN;
      int32_t st;
      try
      {
        st = solve_one(w, X + k * nts, XD + k * nts, XDD + k * nts, o, out, k, detail, value);
      }
      catch (const std::exception &)
      {
        st = ASSEMBLY; // Pinocchio threw on a degenerate iterate: the closures do not assemble
        value = NaN;
      }
      out.status[k] = st;
      out.detail[k] = detail;
      out.value[k] = st == OK ? 0.0 : value;
      if (st != OK)
      {
        nan_row(o, out, k);
        if (o.stop_on_error)
          stopped = true;
      }
    }
  }

  // ------------------------------------------------------------------ Python entry
  // The outputs of one evaluate call, laid out in one numpy allocation: each output is a
  // view of it (base = the arena). One large block is faulted in by 2 MB pages (numpy
  // advises huge pages from 4 MB), where ~35 separate arrays of 0.1-8 MB each are mostly
  // faulted in by 4 KB pages: on the project's machine the kernel's page faults of a
  // separate-array batch cost 0.7-1.4 us per state, a fifth of the core's own time.
  struct Arena
  {
    struct Item
    {
      std::string key;
      std::vector<py::ssize_t> shape;
      bool i32;
      void ** dst;
      size_t offset;
    };
    std::vector<Item> items;
    size_t bytes = 0;

    template<class T>
    void add(const char * key, std::vector<py::ssize_t> shape, T *& dst)
    {
      static_assert(std::is_same<T, double>::value || std::is_same<T, int32_t>::value, "double or int32");
      size_t n = sizeof(T);
      for (auto s : shape)
        n *= (size_t)s;
      items.push_back({key, std::move(shape), std::is_same<T, int32_t>::value, (void **)&dst, bytes});
      bytes += (n + 63) / 64 * 64; // each output on a cache line of its own
    }

    void make(py::dict & res, py::ssize_t N, Out & out)
    {
      py::array_t<double> arena((py::ssize_t)std::max<size_t>(bytes / sizeof(double), 1));
      char * base = (char *)arena.mutable_data();
      for (auto & it : items)
      {
        void * p = base + it.offset;
        *it.dst = p;
        size_t row = it.i32 ? sizeof(int32_t) : sizeof(double);
        for (size_t d = 1; d < it.shape.size(); ++d)
          row *= (size_t)it.shape[d];
        if (N > 0 && row > 0)
          out.rows.emplace_back((char *)p, row);
        if (it.i32)
          res[it.key.c_str()] = py::array_t<int32_t>(it.shape, (int32_t *)p, arena);
        else
          res[it.key.c_str()] = py::array_t<double>(it.shape, (double *)p, arena);
      }
    }
  };

  py::dict Core::evaluate(py::array_t<double, py::array::c_style | py::array::forcecast> X,
                          py::array_t<double, py::array::c_style | py::array::forcecast> XD,
                          py::array_t<double, py::array::c_style | py::array::forcecast> XDD,
                          const py::dict & opts)
  {
    if (X.ndim() != 2 || X.shape(1) != nt)
      throw std::invalid_argument("x: expected shape (N, " + std::to_string(nt) + ")");
    const py::ssize_t N = X.shape(0);
    for (auto * a : {&XD, &XDD})
      if (a->ndim() != 2 || a->shape(0) != N || a->shape(1) != nt)
        throw std::invalid_argument("xdot, xddot: expected the shape of x");
    Options o;
    o.friction = opts.contains("friction") && opts["friction"].cast<bool>();
    o.gravity = !opts.contains("gravity") || opts["gravity"].cast<bool>();
    o.check = !opts.contains("check") || opts["check"].cast<bool>();
    o.kinematics = !opts.contains("kinematics") || opts["kinematics"].cast<bool>();
    o.reduced = !opts.contains("reduced") || opts["reduced"].cast<bool>();
    o.decompose = opts.contains("decompose") && opts["decompose"].cast<bool>();
    o.stop_on_error = !opts.contains("stop_on_error") || opts["stop_on_error"].cast<bool>();
    if (opts.contains("wrench") && !opts["wrench"].is_none())
    {
      const auto wv = opts["wrench"].cast<std::vector<double>>();
      if (wv.size() != 6)
        throw std::invalid_argument("wrench: expected 6 numbers");
      o.has_wrench = true;
      for (int i = 0; i < 6; ++i)
        o.wrench[i] = wv[(size_t)i];
    }
    // per-state arrays stay alive in these holders for the whole call
    py::array_t<double, py::array::c_style | py::array::forcecast> wrenches_arr, tau_arr;
    if (opts.contains("wrenches") && !opts["wrenches"].is_none())
    {
      wrenches_arr = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(opts["wrenches"]);
      if (!wrenches_arr || wrenches_arr.ndim() != 2 || wrenches_arr.shape(0) != N || wrenches_arr.shape(1) != 6)
        throw std::invalid_argument("wrenches: expected shape (N, 6)");
      o.wrenches = wrenches_arr.data();
    }
    if (opts.contains("tau_extra") && !opts["tau_extra"].is_none())
    {
      tau_arr = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(opts["tau_extra"]);
      if (!tau_arr || tau_arr.ndim() != 2 || tau_arr.shape(0) != N || tau_arr.shape(1) != nv)
        throw std::invalid_argument("tau_extra: expected shape (N, nv)");
      o.tau_extra = tau_arr.data();
    }
    if (opts.contains("spring_k") && !opts["spring_k"].is_none())
    {
      o.spring_k = opts["spring_k"].cast<std::vector<double>>();
      o.spring_ref = opts["spring_ref"].cast<std::vector<double>>();
      o.damping = opts["damping"].cast<std::vector<double>>();
      if ((int)o.spring_k.size() != nv || (int)o.spring_ref.size() != nv || (int)o.damping.size() != nv)
        throw std::invalid_argument("spring_k, spring_ref, damping: expected nv numbers each");
    }
    if (opts.contains("warm"))
      o.warm = opts["warm"].cast<int>();
    if (opts.contains("predictor"))
      o.predictor = opts["predictor"].cast<int>();
    if (opts.contains("near"))
      o.near = opts["near"].cast<double>();
    if (opts.contains("smooth"))
      o.smooth = opts["smooth"].cast<double>();
    if (opts.contains("zero_rate"))
      o.zero_rate = opts["zero_rate"].cast<double>();
    if (opts.contains("tol"))
      o.ftol = opts["tol"].cast<double>();
    if (opts.contains("max_iter"))
      o.fmax = opts["max_iter"].cast<int>();
    if (opts.contains("order") && !opts["order"].is_none())
    {
      const auto ord = py::array_t<int64_t, py::array::c_style | py::array::forcecast>::ensure(opts["order"]);
      if (!ord || ord.ndim() != 1)
        throw std::invalid_argument("order: expected a permutation of the N states");
      o.order.assign(ord.data(), ord.data() + ord.size());
      if ((py::ssize_t)o.order.size() != N)
        throw std::invalid_argument("order: expected a permutation of the N states");
      std::vector<char> seen((size_t)N, 0);
      for (const auto k : o.order)
      {
        if (k < 0 || k >= N || seen[(size_t)k])
          throw std::invalid_argument("order: expected a permutation of the N states");
        seen[(size_t)k] = 1;
      }
    }
    if (opts.contains("pinocchio_passes"))
      o.pinocchio_passes = opts["pinocchio_passes"].cast<bool>();
    if (opts.contains("dense_lu"))
      o.dense_lu = opts["dense_lu"].cast<bool>();
    if (opts.contains("threads"))
      o.threads = std::max(1, opts["threads"].cast<int>());
    if (o.kinematics)
    {
      if (opts.contains("angular_frames"))
        o.ang_frames = opts["angular_frames"].cast<std::vector<int>>();
      if (opts.contains("point_frames"))
        o.pt_frames = opts["point_frames"].cast<std::vector<int>>();
      if (opts.contains("rotation_frames"))
        o.rot_frames = opts["rotation_frames"].cast<std::vector<int>>();
    }
    const int nframes = (int)model.frames.size();
    for (const auto * fl : {&o.ang_frames, &o.pt_frames, &o.rot_frames})
      for (int f : *fl)
        if (f < 0 || f >= nframes)
          throw std::invalid_argument("frame id " + std::to_string(f) + " out of range");

    py::dict res;
    Out out;
    Arena arena;
    const py::ssize_t v = nv, t = nt, a_ = na, c_ = nc, j_ = nj, nf = (py::ssize_t)fric.size();
    arena.add("status", {N}, out.status);
    arena.add("detail", {N}, out.detail);
    arena.add("value", {N}, out.value);
    arena.add("newton_iterations", {N}, out.newton);
    auto d = [&](const char * key, std::vector<py::ssize_t> shape, double *& dst) {
      shape.insert(shape.begin(), N);
      arena.add(key, std::move(shape), dst);
    };
    d("q", {v}, out.q);
    d("qdot", {v}, out.qdot);
    d("qddot", {v}, out.qddot);
    d("gamma", {v}, out.gamma);
    d("G", {v, t}, out.G);
    d("J", {t, t}, out.J);
    d("cond_K", {}, out.cond_K);
    d("closure_residual", {}, out.residual);
    d("F", {a_}, out.F);
    d("lam", {c_}, out.lam);
    d("tau_f", {v}, out.tau_f);
    d("joint_force", {j_, 3}, out.jforce);
    d("joint_moment", {j_, 3}, out.jmoment);
    d("friction_change", {}, out.fric_change);
    d("element_power", {nf}, out.power);
    arena.add("friction_iterations", {N}, out.fric_it);
    if (o.reduced)
    {
      d("M_red", {t, t}, out.M_red);
      d("M_CI", {t, t}, out.M_CI);
      d("A", {t, t}, out.A_task);
      d("h", {t}, out.h);
      d("g", {t}, out.g);
      d("lam_ci", {t}, out.lam_ci);
      d("MCI", {t}, out.MCI);
    }
    if (o.kinematics)
    {
      d("angular_J", {(py::ssize_t)o.ang_frames.size(), 3, t}, out.ang_J);
      d("angular_acc", {(py::ssize_t)o.ang_frames.size(), 3}, out.ang_a);
      d("point_J", {(py::ssize_t)o.pt_frames.size(), 3, t}, out.pt_J);
      d("point_acc", {(py::ssize_t)o.pt_frames.size(), 3}, out.pt_a);
      d("rotation", {(py::ssize_t)o.rot_frames.size(), 3, 3}, out.rot);
    }
    if (o.decompose)
    {
      d("sol_M", {t, v}, out.sol_M);
      d("sol_C", {v}, out.sol_C);
      d("sol_G", {v}, out.sol_G);
      d("sol_nofriction", {v}, out.sol_nof);
    }
    arena.make(res, N, out);
    const double * Xp = X.data();
    const double * XDp = XD.data();
    const double * XDDp = XDD.data();
    {
      py::gil_scoped_release release;
      const size_t n = (size_t)N;
      const size_t nth = std::min<size_t>((size_t)o.threads, std::max<size_t>(1, n));
      if (nth <= 1)
        run(Xp, XDp, XDDp, 0, n, o, out);
      else
      {
        std::vector<std::thread> pool;
        for (size_t i = 0; i < nth; ++i)
          pool.emplace_back([&, i] { run(Xp, XDp, XDDp, n * i / nth, n * (i + 1) / nth, o, out); });
        for (auto & th : pool)
          th.join();
      }
    }
    return res;
  }

} // namespace pkm

PYBIND11_MODULE(_core, m)
{
  m.doc() = "pkm-xval compiled reference core: the closed-loop pipeline of pinmodel on Pinocchio";
  m.attr("PINOCCHIO_VERSION") = PINOCCHIO_VERSION;
  // options this build reads (pinmodel.compiled refuses to pass one to a core without it)
  m.attr("FEATURES") = py::make_tuple("wrenches", "tau_extra", "passive");
  m.attr("EIGEN_VERSION") = std::to_string(EIGEN_WORLD_VERSION) + "." + std::to_string(EIGEN_MAJOR_VERSION) + "."
                            + std::to_string(EIGEN_MINOR_VERSION);
  py::class_<pkm::Core>(m, "Core")
    .def(py::init<const std::string &, const py::dict &>(), py::arg("urdf"), py::arg("description"))
    .def_readonly("nq", &pkm::Core::nq)
    .def_readonly("nv", &pkm::Core::nv)
    .def_readonly("nc", &pkm::Core::nc)
    .def_readonly("nt", &pkm::Core::nt)
    .def_readonly("na", &pkm::Core::na)
    .def_readonly("njoints", &pkm::Core::nj)
    .def_property_readonly("nframes", [](const pkm::Core & c) { return (int)c.model.frames.size(); })
    .def_readonly("world_pass", &pkm::Core::world_ok)
    .def_property_readonly("kinematics_pass", [](const pkm::Core & c) { return !c.kin.empty(); })
    .def_property_readonly("k_blocks", [](const pkm::Core & c) { return c.kform.sizes; })
    .def("evaluate", &pkm::Core::evaluate, py::arg("x"), py::arg("xdot"), py::arg("xddot"), py::arg("options"));
}
