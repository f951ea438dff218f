/* ArrayGA's generation in C: SBX crossover, polynomial mutation, duplicate marking and survival ranking.
 *
 * Every function performs the floating-point operations of cfb_pin/optim/ga/operators.py (pymoo's cross_sbx
 * and mut_pm) in the same order, with the random numbers drawn by numpy and passed in, so a seed gives the
 * same children as the numpy operators wherever numpy's power is the C library's pow (every machine without
 * AVX-512; tests/optim/test_ga_kernel.py compares them). Compiled with -ffp-contract=off: no fused
 * multiply-adds. Arrays are C-contiguous float64 (int64 for indexes, uint8 for masks).
 */
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

static double clamp(double v, double lo, double hi) {
  /* np.minimum(np.maximum(v, lo), hi): NaN propagates, as numpy's maximum and minimum do. */
  v = (v >= lo || isnan(v)) ? v : lo;
  return (v <= hi || isnan(v)) ? v : hi;
}

/* SBX: which variables of which mating cross (rand < prob_var, parents apart by more than eps, variable free).
 * parents: (2, m) row indexes into X (n, nv); rand: (m, nv); fixed: (nv,) 1 where xl == xu; cross: (m, nv) out.
 * Returns the number of crossed variables. */
long long cfb_ga_sbx_mask(long long m, long long nv, const double* X, const long long* parents, const double* rand,
                          const unsigned char* fixed, double prob_var, double eps, unsigned char* cross) {
  long long j, v, count = 0;
  for (j = 0; j < m; ++j) {
    const double* a = X + parents[j] * nv;
    const double* b = X + parents[m + j] * nv;
    for (v = 0; v < nv; ++v) {
      unsigned char c = rand[j * nv + v] < prob_var && fabs(a[v] - b[v]) > eps && !fixed[v];
      cross[j * nv + v] = c;
      count += c;
    }
  }
  return count;
}

/* SBX children of the matings, the copied matings, first `population` rows into children (population, nv).
 * draws: [count spread numbers][count exchange numbers][m copy numbers], in numpy's order. */
void cfb_ga_sbx(long long m, long long nv, long long population, const double* X, const long long* parents,
                const unsigned char* cross, const double* xl, const double* xu, double eta, double prob_bin,
                double crossover_probability, const double* draws, long long count, double* children) {
  double* Q = (double*)malloc(sizeof(double) * 2 * m * nv);
  const double* spread = draws;
  const double* exchange = draws + count;
  const double* copy = draws + 2 * count;
  long long j, v, k = 0, row;
  double exponent = 1.0 / (eta + 1.0);
  if (!Q) return;
  for (j = 0; j < m; ++j) {
    const double* a = X + parents[j] * nv;
    const double* b = X + parents[m + j] * nv;
    memcpy(Q + j * nv, a, sizeof(double) * nv);
    memcpy(Q + (m + j) * nv, b, sizeof(double) * nv);
    for (v = 0; v < nv; ++v) {
      double p1, p2, y1, y2, delta, beta, alpha, bound, betaq1, betaq2, c1, c2, r;
      int smaller, first;
      if (!cross[j * nv + v]) continue;
      p1 = a[v];
      p2 = b[v];
      smaller = p1 < p2;
      y1 = smaller ? p1 : p2;
      y2 = smaller ? p2 : p1;
      r = spread[k];
      delta = y2 - y1;
      /* operators._betaq for the spread towards each bound */
      beta = 1.0 + (2.0 * (y1 - xl[v])) / delta;
      alpha = 2.0 - pow(beta, -(eta + 1.0));
      bound = 1.0 / alpha;
      betaq1 = r <= bound ? pow(r * alpha, exponent) : (r > bound ? pow(1.0 / (2.0 - r * alpha), exponent) : 0.0);
      beta = 1.0 + (2.0 * (xu[v] - y2)) / delta;
      alpha = 2.0 - pow(beta, -(eta + 1.0));
      bound = 1.0 / alpha;
      betaq2 = r <= bound ? pow(r * alpha, exponent) : (r > bound ? pow(1.0 / (2.0 - r * alpha), exponent) : 0.0);
      c1 = 0.5 * ((y1 + y2) - betaq1 * delta);
      c2 = 0.5 * ((y1 + y2) + betaq2 * delta);
      first = smaller != ((exchange[k] < prob_bin) ^ (p1 > p2));
      Q[j * nv + v] = first ? c1 : c2;
      Q[(m + j) * nv + v] = first ? c2 : c1;
      ++k;
    }
  }
  for (j = 0; j < 2 * m; ++j)
    for (v = 0; v < nv; ++v) Q[j * nv + v] = clamp(Q[j * nv + v], xl[v], xu[v]);
  for (j = 0; j < m; ++j) {
    if (copy[j] >= crossover_probability) { /* this mating's children are its parents */
      memcpy(Q + j * nv, X + parents[j] * nv, sizeof(double) * nv);
      memcpy(Q + (m + j) * nv, X + parents[m + j] * nv, sizeof(double) * nv);
    }
  }
  for (row = 0; row < population && row < 2 * m; ++row) memcpy(children + row * nv, Q + row * nv, sizeof(double) * nv);
  free(Q);
}

/* Polynomial mutation: which variables mutate (rand < prob, variable free); mutate (n, nv) out; returns the count. */
long long cfb_ga_pm_mask(long long n, long long nv, const double* rand, const unsigned char* fixed, double prob,
                         unsigned char* mutate) {
  long long i, count = 0;
  for (i = 0; i < n * nv; ++i) {
    unsigned char c = rand[i] < prob && !fixed[i % nv];
    mutate[i] = c;
    count += c;
  }
  return count;
}

/* Polynomial mutation of X (n, nv) in place at the marked variables, draws (count,), then the bounds. */
void cfb_ga_pm(long long n, long long nv, double* X, const unsigned char* mutate, const double* xl, const double* xu,
               double eta, const double* draws) {
  long long i, k = 0;
  double exponent = 1.0 / (eta + 1.0);
  for (i = 0; i < n * nv; ++i) {
    long long v = i % nv;
    if (mutate[i]) {
      double x = X[i], lower = xl[v], upper = xu[v], span = upper - lower, r = draws[k++], deltaq;
      if (r <= 0.5) {
        double d1 = (x - lower) / span;
        deltaq = pow(2.0 * r + (1.0 - 2.0 * r) * pow(1.0 - d1, eta + 1.0), exponent) - 1.0;
      } else {
        double d2 = (upper - x) / span;
        deltaq = 1.0 - pow(2.0 * (1.0 - r) + 2.0 * (r - 0.5) * pow(1.0 - d2, eta + 1.0), exponent);
      }
      X[i] = clamp(x + deltaq * span, lower, upper);
    }
    X[i] = clamp(X[i], xl[v], xu[v]);
  }
}

/* ---- survival: duplicates marked by a hash table of rows, then a stable merge sort ---- */

typedef struct {
  unsigned char duplicate;
  double violation, objective;
  long long index;
} Rank;

static int nan_last_less(double a, double b) { return a < b || (isnan(b) && !isnan(a)); }

static int rank_less(const Rank* a, const Rank* b) {
  /* np.lexsort((F, CV, ~unique)): unique rows first, then CV, then J (NaN last, as numpy sorts) */
  if (a->duplicate != b->duplicate) return a->duplicate < b->duplicate;
  if (nan_last_less(a->violation, b->violation)) return 1;
  if (nan_last_less(b->violation, a->violation)) return 0;
  if (nan_last_less(a->objective, b->objective)) return 1;
  if (nan_last_less(b->objective, a->objective)) return 0;
  return a->index < b->index;
}

static uint64_t row_hash(const double* row, long long nv) {
  uint64_t h = 1469598103934665603ULL, bits;
  long long v;
  for (v = 0; v < nv; ++v) {
    double x = row[v] + 0.0; /* -0.0 and 0.0 are the same value */
    memcpy(&bits, &x, sizeof bits);
    h = (h ^ bits) * 1099511628211ULL;
    h ^= h >> 29;
  }
  return h;
}

static int rows_equal(const double* a, const double* b, long long nv) {
  long long v;
  for (v = 0; v < nv; ++v)
    if (!(a[v] == b[v])) return 0;
  return 1;
}

/* duplicate[i] = 1 when row i equals an earlier row (numpy.unique's first occurrences are the 0s). Returns 0, or
 * -1 when out of memory. */
int cfb_ga_duplicates(long long n, long long nv, const double* X, unsigned char* duplicate) {
  long long size = 16, i;
  long long* table;
  while (size < 2 * n) size <<= 1;
  table = (long long*)malloc(sizeof(long long) * size);
  if (!table) return -1;
  for (i = 0; i < size; ++i) table[i] = -1;
  for (i = 0; i < n; ++i) {
    uint64_t slot = row_hash(X + i * nv, nv) & (uint64_t)(size - 1);
    duplicate[i] = 0;
    while (table[slot] >= 0) {
      if (rows_equal(X + table[slot] * nv, X + i * nv, nv)) {
        duplicate[i] = 1;
        break;
      }
      slot = (slot + 1) & (uint64_t)(size - 1);
    }
    if (!duplicate[i]) table[slot] = i;
  }
  free(table);
  return 0;
}

/* The first `keep` rows of the ranking (unique first, then CV, then J, stable) into order (keep,). Returns 0 or -1. */
int cfb_ga_survivors(long long n, long long nv, const double* X, const double* F, const double* CV, long long keep,
                     long long* order) {
  Rank *ranks = (Rank*)malloc(sizeof(Rank) * n), *buffer = (Rank*)malloc(sizeof(Rank) * n), *from, *to, *swap;
  unsigned char* duplicate = (unsigned char*)malloc(n > 0 ? n : 1);
  long long i, width;
  if (!ranks || !buffer || !duplicate || cfb_ga_duplicates(n, nv, X, duplicate) != 0) {
    free(ranks); free(buffer); free(duplicate);
    return -1;
  }
  for (i = 0; i < n; ++i) {
    ranks[i].duplicate = duplicate[i];
    ranks[i].violation = CV[i];
    ranks[i].objective = F[i];
    ranks[i].index = i;
  }
  from = ranks;
  to = buffer;
  for (width = 1; width < n; width <<= 1) { /* bottom-up merge sort: stable */
    long long start;
    for (start = 0; start < n; start += 2 * width) {
      long long mid = start + width < n ? start + width : n, end = start + 2 * width < n ? start + 2 * width : n;
      long long a = start, b = mid, out = start;
      while (a < mid && b < end) to[out++] = rank_less(&from[b], &from[a]) ? from[b++] : from[a++];
      while (a < mid) to[out++] = from[a++];
      while (b < end) to[out++] = from[b++];
    }
    swap = from; from = to; to = swap;
  }
  for (i = 0; i < keep && i < n; ++i) order[i] = from[i].index;
  free(ranks); free(buffer); free(duplicate);
  return 0;
}
