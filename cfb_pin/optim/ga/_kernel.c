/* ArrayGA's generation in C: numpy's draws, SBX crossover, polynomial mutation, duplicate marking and survival.
 *
 * Every function performs the floating-point operations of cfb_pin/optim/ga/operators.py (pymoo's cross_sbx
 * and mut_pm) in the same order, so a seed gives the same children as the numpy operators wherever numpy's
 * power is the C library's pow (every machine without AVX-512; tests/optim/test_ga_kernel.py compares them).
 * The random numbers are either drawn by numpy and passed in, or drawn here from the run's own numpy bit
 * generator (its bitgen_t) exactly as numpy's Generator.random and Generator.integers draw them.
 * Compiled with -ffp-contract=off: no fused multiply-adds. Arrays are C-contiguous float64 (int64 for
 * indexes, uint8 for masks).
 */
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

/* ---- numpy's draws ---- */

typedef struct { /* numpy/random/bitgen.h */
  void* state;
  uint64_t (*next_uint64)(void* st);
  uint32_t (*next_uint32)(void* st);
  double (*next_double)(void* st);
  uint64_t (*next_raw)(void* st);
} bitgen_t;

/* Generator.random(out=...): next_double in order (numpy's random_standard_uniform_fill). */
void cfb_ga_doubles(bitgen_t* bg, long long count, double* out) {
  long long i;
  for (i = 0; i < count; ++i) out[i] = bg->next_double(bg->state);
}

/* Generator.integers(0, n, count) of int64, 1 <= n <= 2^32: numpy's random_bounded_uint64_fill with rng = n - 1,
 * which is Lemire's method on next_uint32 (buffered_bounded_lemire_uint32), next_uint32 itself for rng = 2^32 - 1
 * and no draw at all for rng = 0. */
void cfb_ga_integers(bitgen_t* bg, long long n, long long count, long long* out) {
  const uint32_t rng = (uint32_t)(n - 1), rng_excl = rng + 1;
  long long i;
  if (rng == 0) {
    for (i = 0; i < count; ++i) out[i] = 0;
    return;
  }
  if (rng == 0xFFFFFFFFUL) {
    for (i = 0; i < count; ++i) out[i] = (long long)bg->next_uint32(bg->state);
    return;
  }
  for (i = 0; i < count; ++i) {
    uint64_t m = (uint64_t)bg->next_uint32(bg->state) * rng_excl;
    uint32_t leftover = (uint32_t)(m & 0xFFFFFFFFUL);
    if (leftover < rng_excl) {
      const uint32_t threshold = (UINT32_MAX - rng) % rng_excl;
      while (leftover < threshold) {
        m = (uint64_t)bg->next_uint32(bg->state) * rng_excl;
        leftover = (uint32_t)(m & 0xFFFFFFFFUL);
      }
    }
    out[i] = (long long)(m >> 32);
  }
}

/* ---- SBX and polynomial mutation ---- */

static double clamp(double v, double lo, double hi) {
  /* np.minimum(np.maximum(v, lo), hi): NaN propagates, as numpy's maximum and minimum do (selects, no branches). */
  v = v < lo ? lo : v;
  return v > hi ? hi : v;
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
      unsigned char c = (rand[j * nv + v] < prob_var) & (fabs(a[v] - b[v]) > eps) & !fixed[v];
      cross[j * nv + v] = c;
      count += c;
    }
  }
  return count;
}

/* operators._betaq's alpha = 2 - beta^-(eta + 1), without pow where it is 2.0 exactly: for beta >= big =
 * 2^(54 / (eta + 1)), beta^-(eta + 1) <= 2^-54 (to a relative 1e-13 for eta <= 1000), and so is pow's result
 * to within its error of an ulp, and 2 - p rounds to 2 for every p <= 2^-53. */
static double sbx_alpha(double beta, double eta, double big) {
  return beta >= big ? 2.0 : 2.0 - pow(beta, -(eta + 1.0));
}

/* operators._betaq: the spread factor of SBX for the uniform number r and alpha (0 where alpha is NaN). */
static double betaq(double alpha, double r, double exponent) {
  double bound = 1.0 / alpha;
  return r <= bound ? pow(r * alpha, exponent) : (r > bound ? pow(1.0 / (2.0 - r * alpha), exponent) : 0.0);
}

/* SBX children of the matings, the copied matings, first `population` rows into children (population, nv), rows
 * j and m + j the children of mating j. draws: [count spread numbers][count exchange numbers][m copy numbers], in
 * numpy's order; spare: (nv,) scratch for the second child of the last mating when population is odd. A copied
 * mating's crossings are not computed: its children are its parents (not clamped, as in pymoo). */
void cfb_ga_sbx(long long m, long long nv, long long population, const double* X, const long long* parents,
                const unsigned char* cross, const double* xl, const double* xu, double eta, double prob_bin,
                double crossover_probability, const double* draws, long long count, double* spare, double* children) {
  const double* spread = draws;
  const double* exchange = draws + count;
  const double* copy = draws + 2 * count;
  long long j, v, k = 0;
  double exponent = 1.0 / (eta + 1.0), big = pow(2.0, 54.0 / (eta + 1.0));
  for (j = 0; j < m; ++j) {
    const double* a = X + parents[j] * nv;
    const double* b = X + parents[m + j] * nv;
    const unsigned char* crossed = cross + j * nv;
    double* first_child = children + j * nv;
    double* second_child = m + j < population ? children + (m + j) * nv : spare;
    if (copy[j] >= crossover_probability) {
      memcpy(first_child, a, sizeof(double) * nv);
      memcpy(second_child, b, sizeof(double) * nv);
      for (v = 0; v < nv; ++v) k += crossed[v];
      continue;
    }
    for (v = 0; v < nv; ++v) {
      double p1 = a[v], p2 = b[v], c1 = p1, c2 = p2;
      if (crossed[v]) {
        int smaller = p1 < p2, first;
        double y1 = smaller ? p1 : p2, y2 = smaller ? p2 : p1, delta = y2 - y1, alpha1, alpha2, betaq1, betaq2;
        alpha1 = sbx_alpha(1.0 + (2.0 * (y1 - xl[v])) / delta, eta, big);
        alpha2 = sbx_alpha(1.0 + (2.0 * (xu[v] - y2)) / delta, eta, big);
        betaq1 = betaq(alpha1, spread[k], exponent);
        betaq2 = alpha2 == alpha1 ? betaq1 : betaq(alpha2, spread[k], exponent); /* the same numbers: the same pow */
        c1 = 0.5 * ((y1 + y2) - betaq1 * delta);
        c2 = 0.5 * ((y1 + y2) + betaq2 * delta);
        first = smaller != ((exchange[k] < prob_bin) ^ (p1 > p2));
        if (!first) { /* exchanged */
          double swap = c1;
          c1 = c2;
          c2 = swap;
        }
        ++k;
      }
      first_child[v] = clamp(c1, xl[v], xu[v]);
      second_child[v] = clamp(c2, xl[v], xu[v]);
    }
  }
}

/* Polynomial mutation: which variables mutate (rand < prob, variable free); mutate (n, nv) out; returns the count. */
long long cfb_ga_pm_mask(long long n, long long nv, const double* rand, const unsigned char* fixed, double prob,
                         unsigned char* mutate) {
  long long i, v, count = 0;
  for (i = 0; i < n; ++i)
    for (v = 0; v < nv; ++v) {
      unsigned char c = (rand[i * nv + v] < prob) & !fixed[v];
      mutate[i * nv + v] = c;
      count += c;
    }
  return count;
}

/* Polynomial mutation of X (n, nv) in place at the marked variables, draws (count,), then the bounds. */
void cfb_ga_pm(long long n, long long nv, double* X, const unsigned char* mutate, const double* xl, const double* xu,
               double eta, const double* draws) {
  long long i, v, k = 0;
  double exponent = 1.0 / (eta + 1.0);
  for (i = 0; i < n; ++i, X += nv, mutate += nv) /* row by row: no division per number */
    for (v = 0; v < nv; ++v) {
      if (mutate[v]) {
        double x = X[v], lower = xl[v], upper = xu[v], span = upper - lower, r = draws[k++], deltaq;
        if (r <= 0.5) {
          double d1 = (x - lower) / span;
          deltaq = pow(2.0 * r + (1.0 - 2.0 * r) * pow(1.0 - d1, eta + 1.0), exponent) - 1.0;
        } else {
          double d2 = (upper - x) / span;
          deltaq = 1.0 - pow(2.0 * (1.0 - r) + 2.0 * (r - 0.5) * pow(1.0 - d2, eta + 1.0), exponent);
        }
        X[v] = clamp(x + deltaq * span, lower, upper);
      }
      X[v] = clamp(X[v], xl[v], xu[v]);
    }
}

/* One generation's children (population, nv) of the ranked population X (n, nv), drawing from bg what
 * KernelGeneration.offspring_numpy_draws draws with numpy, in the same order: two integers fills of (2, m) for the
 * tournaments, the crossover mask, [spread, exchange, copy numbers, mutation mask], the mutation numbers.
 * settings: crossover eta, crossover probability, mutation eta, mutation probability, prob_var, prob_bin, eps.
 * Scratch: parents (4m), cross (m nv), mutate (population nv), draws (3 m nv + m + 2 population nv), spare (nv). */
void cfb_ga_offspring(bitgen_t* bg, long long n, long long nv, long long population, const double* X,
                      const double* xl, const double* xu, const unsigned char* fixed, const double* settings,
                      long long* parents, unsigned char* cross, unsigned char* mutate, double* draws, double* spare,
                      double* children) {
  const long long m = (population + 1) / 2;
  double* tail = draws + m * nv;
  long long i, crossed, mutated;
  cfb_ga_integers(bg, n, 2 * m, parents);
  cfb_ga_integers(bg, n, 2 * m, parents + 2 * m);
  for (i = 0; i < 2 * m; ++i) parents[i] = parents[2 * m + i] < parents[i] ? parents[2 * m + i] : parents[i];
  cfb_ga_doubles(bg, m * nv, draws);
  crossed = cfb_ga_sbx_mask(m, nv, X, parents, draws, fixed, settings[4], settings[6], cross);
  cfb_ga_doubles(bg, 2 * crossed + m + population * nv, tail);
  cfb_ga_sbx(m, nv, population, X, parents, cross, xl, xu, settings[0], settings[5], settings[1], tail, crossed, spare,
             children);
  mutated = cfb_ga_pm_mask(population, nv, tail + 2 * crossed + m, fixed, settings[3], mutate);
  tail += 2 * crossed + m + population * nv;
  cfb_ga_doubles(bg, mutated, tail);
  cfb_ga_pm(population, nv, children, mutate, xl, xu, settings[2], tail);
}

/* ---- survival: total violations, duplicates marked by a hash table of rows, a merge sort, the gathered rows ---- */

/* The rows of two blocks read as one array: first the parents (np rows), then the children. */
typedef struct {
  long long np, nc, width;
  const double *parents, *children;
} Blocks;

static const double* block_row(const Blocks* b, long long i) {
  return i < b->np ? b->parents + i * b->width : b->children + (i - b->np) * b->width;
}

/* numpy's sum of np.maximum(row, 0) over a contiguous row (pairwise_sum: 8 accumulators up to 128 numbers). */
static double positive(double g) { return g < 0.0 ? 0.0 : g; /* NaN stays NaN, as in np.maximum */ }

static double violation(const double* g, long long n) {
  double r[8], res = -0.0;
  long long i, j;
  if (n < 8) {
    for (i = 0; i < n; ++i) res += positive(g[i]);
    return res;
  }
  if (n > 128) {
    long long half = n / 2;
    half -= half % 8;
    return violation(g, half) + violation(g + half, n - half);
  }
  for (j = 0; j < 8; ++j) r[j] = positive(g[j]);
  for (i = 8; i < n - (n % 8); i += 8)
    for (j = 0; j < 8; ++j) r[j] += positive(g[i + j]);
  res = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]));
  for (; i < n; ++i) res += positive(g[i]);
  return res;
}

/* CV (n,) of the margins G (n, ng): total_violation(G) of cfb_pin/optim/ga/problem.py on a C-contiguous G. */
void cfb_ga_violations(long long n, long long ng, const double* G, double* CV) {
  long long i;
  for (i = 0; i < n; ++i) CV[i] = 0.0 + violation(G + i * ng, ng);
}

static uint64_t row_hash(const double* row, long long nv) {
  /* a sum of the numbers' bits times odd multipliers (independent products), then mixed into the low bits */
  uint64_t h = 0, bits, multiplier = 0x9E3779B97F4A7C15ULL;
  long long v;
  for (v = 0; v < nv; ++v, multiplier += 0x632BE59BD9B4E01AULL) {
    double x = row[v] + 0.0; /* -0.0 and 0.0 are the same value */
    memcpy(&bits, &x, sizeof bits);
    h += bits * (multiplier | 1);
  }
  h ^= h >> 32;
  h *= 0xD6E8FEB86659FD93ULL;
  return h ^ (h >> 29);
}

static int rows_equal(const double* a, const double* b, long long nv) {
  long long v;
  for (v = 0; v < nv; ++v)
    if (!(a[v] == b[v])) return 0;
  return 1;
}

/* duplicate[i] = 1 when row i equals an earlier row (numpy.unique's first occurrences are the 0s); 0, or -1. */
static int mark_duplicates(const Blocks* X, unsigned char* duplicate) {
  long long n = X->np + X->nc, size = 16, i;
  long long* table;
  while (size < 2 * n) size <<= 1;
  table = (long long*)malloc(sizeof(long long) * size);
  if (!table) return -1;
  for (i = 0; i < size; ++i) table[i] = -1;
  for (i = 0; i < n; ++i) {
    uint64_t slot = row_hash(block_row(X, i), X->width) & (uint64_t)(size - 1);
    duplicate[i] = 0;
    while (table[slot] >= 0) {
      if (rows_equal(block_row(X, table[slot]), block_row(X, i), X->width)) {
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

int cfb_ga_duplicates(long long n, long long nv, const double* X, unsigned char* duplicate) {
  Blocks rows = {0, n, nv, X, X};
  return mark_duplicates(&rows, duplicate);
}

/* A row's place in the ranking np.lexsort((F, CV, ~unique)): unique rows first, then CV, then J, then the index.
 * CV and J are mapped to integers of the same order (-0.0 as 0.0, every NaN equal and last, as numpy sorts). */
typedef struct {
  uint64_t violation, objective;
  long long index;
  unsigned char duplicate;
} Rank;

static uint64_t order_key(double x) {
  uint64_t bits;
  if (isnan(x)) return UINT64_MAX;
  x += 0.0;
  memcpy(&bits, &x, sizeof bits);
  return (bits >> 63) ? ~bits : bits | 0x8000000000000000ULL;
}

static int rank_less(const Rank* a, const Rank* b) {
  if (a->duplicate != b->duplicate) return a->duplicate < b->duplicate;
  if (a->violation != b->violation) return a->violation < b->violation;
  if (a->objective != b->objective) return a->objective < b->objective;
  return a->index < b->index;
}

/* Bottom-up merge sort of ranks (n) with buffer (n); returns the sorted one of the two. */
static Rank* sort_ranks(Rank* from, Rank* to, long long n) {
  long long width, start;
  for (width = 1; width < n; width <<= 1) {
    Rank* swap;
    for (start = 0; start < n; start += 2 * width) {
      long long mid = start + width < n ? start + width : n, end = start + 2 * width < n ? start + 2 * width : n;
      long long a = start, b = mid, out = start;
      while (a < mid && b < end) {
        int take = rank_less(&from[b], &from[a]);
        to[out++] = *(take ? from + b : from + a);
        b += take;
        a += !take;
      }
      while (a < mid) to[out++] = from[a++];
      while (b < end) to[out++] = from[b++];
    }
    swap = from;
    from = to;
    to = swap;
  }
  return from;
}

/* ranks (n) sorted, with buffer (n): untouched when already in order (the ranked parents). */
static const Rank* sorted(Rank* ranks, Rank* buffer, long long n) {
  long long i;
  for (i = 1; i < n; ++i)
    if (rank_less(&ranks[i], &ranks[i - 1])) return sort_ranks(ranks, buffer, n);
  return ranks;
}

/* Survival of parents + children (np + nc rows, read as their concatenation): the first `keep` rows of the ranking
 * into order (keep,) and, unless Xo is NULL, their X, F, G, CV into Xo, Fo, Go, CVo. CVc (nc,) holds the children's
 * violations, computed here from Gc when compute_cv is 1. Returns 0, or -1 when out of memory. */
int cfb_ga_survive(long long np, long long nc, long long nv, long long ng, const double* Xp, const double* Fp,
                   const double* Gp, const double* CVp, const double* Xc, const double* Fc, const double* Gc,
                   double* CVc, int compute_cv, long long keep, long long* order, double* Xo, double* Fo, double* Go,
                   double* CVo) {
  const long long n = np + nc;
  Rank *ranks = (Rank*)malloc(sizeof(Rank) * (n + 1)), *buffer = (Rank*)malloc(sizeof(Rank) * (n + 1));
  const Rank *parent, *child;
  unsigned char* duplicate = (unsigned char*)malloc(n + 1);
  Blocks rows = {np, nc, nv, Xp, Xc};
  long long i, a, b;
  if (!ranks || !buffer || !duplicate || mark_duplicates(&rows, duplicate) != 0) {
    free(ranks);
    free(buffer);
    free(duplicate);
    return -1;
  }
  if (compute_cv) cfb_ga_violations(nc, ng, Gc, CVc);
  for (i = 0; i < n; ++i) {
    ranks[i].duplicate = duplicate[i];
    ranks[i].violation = order_key(i < np ? CVp[i] : CVc[i - np]);
    ranks[i].objective = order_key(i < np ? Fp[i] : Fc[i - np]);
    ranks[i].index = i;
  }
  parent = sorted(ranks, buffer, np);
  child = sorted(ranks + np, buffer + np, nc);
  for (i = 0, a = 0, b = 0; i < keep && i < n; ++i) { /* the two sorted runs merged, up to keep rows */
    const Rank* next = (b < nc && (a >= np || rank_less(&child[b], &parent[a]))) ? &child[b++] : &parent[a++];
    long long k = next->index, c = k - np;
    order[i] = k;
    if (!Xo) continue;
    memcpy(Xo + i * nv, k < np ? Xp + k * nv : Xc + c * nv, sizeof(double) * nv);
    memcpy(Go + i * ng, k < np ? Gp + k * ng : Gc + c * ng, sizeof(double) * ng);
    Fo[i] = k < np ? Fp[k] : Fc[c];
    CVo[i] = k < np ? CVp[k] : CVc[c];
  }
  free(ranks);
  free(buffer);
  free(duplicate);
  return 0;
}
