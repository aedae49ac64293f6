// The small symmetric factorisation the solver's linear algebra shares
// (internal): LDL^T without pivoting or square roots, fully unrolled for a
// compile-time size (the QP's 6..9 rows, the pinned walk's 9 unknowns).
#pragma once

namespace pcc::detail {

// The QP's loops run over compile-time sizes (6..9): fully unrolled, their
// small arrays stay in registers (rolled, GCC keeps them in memory and the
// factorisation stalls on store-to-load forwarding; about 35 % slower).
#if defined(__clang__)
#define PCC_UNROLL _Pragma("unroll")
#elif defined(__GNUC__)
#define PCC_UNROLL _Pragma("GCC unroll 9")
#else
#define PCC_UNROLL
#endif

// LDL^T factor (L unit lower, with the inverse of D) of the N x N symmetric
// positive definite M + reg I, from M's lower triangle; unrolled for the
// fixed N (Eigen's LLT goes through dynamic blocks and costs several times
// more at these sizes), and without Cholesky's square roots: one division
// per column on the dependency chain. False when M + reg I is not positive
// definite.
template <int N>
bool ldlt(const double (&M)[N][N], double reg, double (&L)[N][N], double (&inv_d)[N]) {
  double D[N];
  PCC_UNROLL
  for (int j = 0; j < N; ++j) {
    double v[N];  // L(j, k) d_k
    double d = M[j][j] + reg;
    PCC_UNROLL
    for (int k = 0; k < j; ++k) {
      v[k] = L[j][k] * D[k];
      d -= L[j][k] * v[k];
    }
    if (!(d > 0.0)) return false;
    const double inv = 1.0 / d;
    D[j] = d;
    inv_d[j] = inv;
    PCC_UNROLL
    for (int i = j + 1; i < N; ++i) {
      double m = M[i][j];
      PCC_UNROLL
      for (int k = 0; k < j; ++k) m -= L[i][k] * v[k];
      L[i][j] = m * inv;
    }
  }
  return true;
}

// Solves (L D L^T) z = b in place (two right-hand sides are two calls side
// by side: their dependency chains overlap).
template <int N>
void ldlt_solve(const double (&L)[N][N], const double (&inv_d)[N], double (&z)[N]) {
  PCC_UNROLL
  for (int i = 0; i < N; ++i) {
    double a = z[i];
    PCC_UNROLL
    for (int k = 0; k < i; ++k) a -= L[i][k] * z[k];
    z[i] = a;
  }
  PCC_UNROLL
  for (int i = 0; i < N; ++i) z[i] *= inv_d[i];
  PCC_UNROLL
  for (int i = N - 1; i >= 0; --i) {
    double a = z[i];
    PCC_UNROLL
    for (int k = i + 1; k < N; ++k) a -= L[k][i] * z[k];
    z[i] = a;
  }
}

}  // namespace pcc::detail
