/* The event-driven anchor: the model at the practical limit, in C (issue 15).
 *
 * A stand-alone program with the same statistics as weaverbots' engines: it
 * runs trials first .. first + count - 1 of a point whose seed (BLAKE2b,
 * computed by the caller) is given, with SplitMix64 and the trial keying of
 * weaverbots.rng ported exactly, and consumes each trial's stream in the
 * reference engine's order, so its outcomes are those of the reference
 * engine trial for trial (bench/bench_limit.py checks that).
 *
 * The algorithm (issue 15): with fixed state durations every kind of event is
 * a first-in-first-out queue of (step, robots as a bit mask):
 *
 *   decisions  (S -> F), pushed at a give-up or a turn-back for
 *              t + b_time + s_time: the return from B (B -> S) changes nothing
 *              any robot sees and draws nothing, so it gets no event of its own;
 *              robots being released are a second, precomputed source;
 *   arrivals   (F -> W, or F -> B at a full object), pushed at a decision step
 *              for t + f_time;
 *   give-ups   (W -> B), pushed at an arrival step for t + w_time (with
 *              reset_wait, the waiters of a joined object move to the newest
 *              entry and leave their old one).
 *
 * Decisions are taken lazily: all those due up to the next step T that changes
 * N (the smaller head of arrivals and give-ups; an arrival a decision causes
 * before T becomes T), in step order, robots in index order (the reference's
 * draw order), each on the snapshot of N of its step's start, which is that
 * before T's changes, so they all share one summary. Arrivals and give-ups are
 * applied in robot index order, so a capacity check sees lower-indexed robots'
 * moves. Decision summaries (Vmax, Vmin, the objects at Vmax, Ke) are
 * recomputed only at the first decision after N changed, from a bit mask of
 * the lifted objects; the j-th unlifted object is one pdep away. rvb's target
 * is a table lookup on the heading, itself one multiply-add on the draw (a line
 * whose coefficients are set per snapshot), with the reference's operations as
 * the exact fallback next to a half-way heading. The completion test runs only
 * after arrivals, only at the best objects joined.
 *
 * Limits: at most 64 robots and 64 objects; the four rules of the paper.
 *
 * Usage (all arguments positional; bench/bench_limit.py builds them):
 *   limit RULE UNITS SHUFFLED PSEED FIRST COUNT ROBOTS N0 CAPACITY S F W B
 *         RELEASE_INTERVAL TIME_LIMIT ALPHA KE_BASE RESET_WAIT RVB_ON_EQUAL
 * RULE: 0 random, 1 local, 2 exploring, 3 rvb. UNITS: comma-separated, as laid
 * out (or in scenario order when SHUFFLED is 1). Durations, release interval
 * and limit as the fast engine passes them (already shortened to what can
 * matter within the time limit).
 * Prints one line: count successes time_sum at_sum fingerprint seconds cpu_seconds
 * (the trial loop's wall-clock and CPU time; fingerprint: sum over trials k of (k + 1) * (time + 2) * (at + 2) mod 2**64,
 * time and at being -1 on failure).
 */

#include <immintrin.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

typedef uint64_t u64;
typedef int64_t i64;

#define GOLDEN 0x9E3779B97F4A7C15ULL
#define BIG INT64_MAX
#define RING 128 /* > 64 robots: each live queue entry holds at least one robot */
#define RMASK (RING - 1)

static inline u64 mix64(u64 z) {
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31);
}

static inline u64 trial_key(u64 pseed, u64 trial) {
    return mix64(pseed ^ mix64(trial * 0xD1B54A32D192ED03ULL + GOLDEN));
}

static inline double next_double(u64 *s) {
    *s += GOLDEN;
    return (double)(mix64(*s) >> 11) * (1.0 / 9007199254740992.0);
}

/* rng.below: floor(u * k), no draw when k <= 1 */
static inline i64 below(u64 *s, i64 k) {
    if (k <= 1) return 0;
    i64 j = (i64)(next_double(s) * (double)k);
    return j < k ? j : k - 1;
}

/* index of the j-th set bit of m (ascending) */
static inline int nth_bit(u64 m, i64 j) { return __builtin_ctzll(_pdep_u64(1ULL << j, m)); }

enum { R_RANDOM, R_LOCAL, R_EXPLORING, R_RVB };

struct point { /* the parameters, as parsed */
    int rule, n, shuffled, robots, reset_wait, on_equal;
    u64 pseed;
    i64 first, count, n0, cap, s_time, f_time, w_time, b_time, ri, limit;
    double alpha, ke_base, base[64];
};

struct totals {
    i64 successes, time_sum, at_sum;
    u64 fingerprint;
};

/* All trials of the point. Always inlined into a call per (rule, reset_wait)
 * with both constants, so each copy holds only its rule's decision. */
static inline __attribute__((always_inline)) void simulate(const struct point *P, const int rule,
                                                           const int reset_wait, struct totals *out) {
    const int n = P->n, shuffled = P->shuffled, robots = P->robots, on_equal = P->on_equal;
    const u64 pseed = P->pseed;
    const i64 first = P->first, count = P->count, n0 = P->n0, cap = P->cap;
    const i64 s_time = P->s_time, f_time = P->f_time, w_time = P->w_time, b_time = P->b_time;
    const i64 ri = P->ri, limit = P->limit;
    const double alpha = P->alpha, ke_base = P->ke_base;
    const double *base = P->base;
    double umax = base[0];
    for (int i = 1; i < n; i++) umax = base[i] > umax ? base[i] : umax;
    const u64 full = n == 64 ? ~0ULL : (1ULL << n) - 1;
    const double nf = (double)n;
    const double spacing = nf / 360.0; /* objects per degree */
    int wrap[192]; /* wrap[k] = (k - n) mod n for k in [0, 3n) */
    for (int k = 0; k < 3 * n; k++) wrap[k] = k % n;
    /* return + next scan in one delay, without overflow near 2**62 */
    const i64 bs = (b_time < limit + 1 - s_time ? b_time : limit + 1 - s_time) + s_time;
    /* first decision step of each robot (release + s_time - 1), BIG past the limit */
    i64 rel[65];
    for (int r = 0; r < robots; r++)
        rel[r] = (ri > 0 && r > (limit - 1) / ri) ? BIG : r * ri + s_time - 1;
    rel[robots] = BIG;

    double units[64];
    i64 occ[64];
    u64 waiting[64]; /* robots in W at each object (reset_wait only) */
    double val[64]; /* V_i = U_i N_i, kept as N changes */
    int tgt[64];
    i64 dT[RING], aT[RING], gT[RING];
    u64 dM[RING], aM[RING], gM[RING];
    memcpy(units, base, sizeof(double) * n);
    u64 bestmask = 0;
    for (int i = 0; i < n; i++)
        if (units[i] == umax) bestmask |= 1ULL << i;

    i64 successes = 0, time_sum = 0, at_sum = 0;
    u64 fingerprint = 0;
    for (i64 k = 0; k < count; k++) {
        u64 st = trial_key(pseed, (u64)(first + k));
        if (shuffled) {
            memcpy(units, base, sizeof(double) * n);
            for (int i = n - 1; i > 0; i--) {
                i64 j = below(&st, i + 1);
                double tmp = units[i];
                units[i] = units[j];
                units[j] = tmp;
            }
            bestmask = 0;
            for (int i = 0; i < n; i++)
                if (units[i] == umax) bestmask |= 1ULL << i;
        }
        memset(occ, 0, sizeof(i64) * n);
        memset(val, 0, sizeof(double) * n);
        if (reset_wait) memset(waiting, 0, sizeof(u64) * n);
        u64 lifted = 0;
        int dirty = 1, nl = 0, nt = 0;
        u64 tiemask = 0;
        double vmax = 0.0, vmin = 0.0, ke = -1.0, lineA = 0.0, lineB = 0.0;
        unsigned dh = 0, dt = 0, ah = 0, at = 0, gh = 0, gt = 0;
        int nrel = 0;
        i64 res_t = -1, res_at = -1;

        for (;;) {
            /* T: the next step that changes N */
            i64 A = ah != at ? aT[ah & RMASK] : BIG;
            while (gh != gt && gM[gh & RMASK] == 0) gh++; /* emptied by resets */
            i64 G = gh != gt ? gT[gh & RMASK] : BIG;
            i64 T = A < G ? A : G;

            /* lazy decisions: every decision step D <= T (and before the limit), in
             * step order, each on the snapshot of N before T's changes, which is
             * that of D's start; an arrival they cause before T becomes T */
            for (;;) {
                i64 D = rel[nrel];
                if (dh != dt && dT[dh & RMASK] < D) D = dT[dh & RMASK];
                if (D > T || D >= limit) break;
                u64 M = 0;
                if (dh != dt && dT[dh & RMASK] == D) M = dM[dh++ & RMASK];
                while (rel[nrel] == D) M |= 1ULL << nrel++;
                aT[at & RMASK] = D + f_time;
                aM[at++ & RMASK] = M;
                if (D + f_time < T) T = D + f_time;
                if (rule != R_RANDOM && dirty) {
                    /* one pass over the lifted objects (few: a mask's set bits) */
                    vmax = 0.0;
                    vmin = INFINITY;
                    tiemask = 0;
                    for (u64 m = lifted; m; m &= m - 1) {
                        int i = __builtin_ctzll(m);
                        double v = val[i];
                        if (v > vmax) {
                            vmax = v;
                            tiemask = 0;
                        }
                        tiemask |= (u64)(v == vmax) << i;
                        vmin = v < vmin ? v : vmin;
                    }
                    nl = __builtin_popcountll(lifted);
                    nt = __builtin_popcountll(tiemask);
                    dirty = 0;
                    ke = -1.0;
                }
                for (; M; M &= M - 1) {
                    int r = __builtin_ctzll(M);
                    i64 g;
                    if (rule == R_RANDOM) {
                        g = below(&st, n);
                    } else if (rule == R_LOCAL) {
                        g = nl > 0 ? nth_bit(tiemask, below(&st, nt)) : below(&st, n);
                    } else if ((nl >= 2 && vmax > vmin) || (rule == R_RVB && on_equal && nl >= 2)) {
                        i64 b = nth_bit(tiemask, below(&st, nt));
                        if (rule == R_EXPLORING) {
                            g = b;
                        } else {
                            if (ke < 0.0) {
                                double rv = vmax / vmin; /* eq. 3 */
                                ke = ke_base / (alpha == 1.0 ? rv : pow(rv, alpha)); /* eq. 4 */
                                /* the heading in object spacings, plus N, as a line in
                                 * the draw's top 53 bits q: y = q A + (b + B) */
                                lineA = 2.0 * ke * spacing * (1.0 / 9007199254740992.0);
                                lineB = 0.5 + nf - ke * spacing;
                            }
                            st += GOLDEN;
                            double q = (double)(i64)(mix64(st) >> 11);
                            /* floor(b + theta N / 360 + 1/2) mod N with theta = Ke (2u - 1)
                             * (eq. 5), the reference's operations, is computed here
                             * through the line above: its y is within 1e-12 of the exact
                             * value, so where y is farther than 1e-9 from an integer the
                             * floors agree; else the reference's operations decide. The
                             * heading stays within one lap (|theta| <= 180), so y lies
                             * in (0, 3N) and a table wraps it. */
                            double y = q * lineA + ((double)b + lineB);
                            i64 k = (i64)y;
                            double frac = y - (double)k;
                            if (frac < 1e-9 || frac > 1.0 - 1e-9) {
                                double theta = ke * (2.0 * (q * (1.0 / 9007199254740992.0)) - 1.0);
                                k = (i64)floor((double)b + theta * nf / 360.0 + 0.5) + n;
                            }
                            g = wrap[k];
                        }
                    } else if (nl == n) {
                        g = below(&st, n);
                    } else { /* the j-th unlifted object */
                        g = nth_bit(~lifted & full, below(&st, n - nl));
                    }
                    tgt[r] = (int)g;
                }
            }

            if (T >= limit) break;

            { /* the step T: arrivals and give-ups, in robot order */
                u64 AM = 0, GM = 0;
                if (ah != at && aT[ah & RMASK] == T) AM = aM[ah++ & RMASK];
                if (G == T) GM = gM[gh++ & RMASK];
                u64 joined_r = 0, joined_o = 0, back = GM;
                if (cap > 0 && AM && GM) { /* interleaved: a give-up may free room */
                    for (u64 m = AM | GM; m; m &= m - 1) {
                        int r = __builtin_ctzll(m);
                        u64 bit = 1ULL << r;
                        int g = tgt[r];
                        if (GM & bit) {
                            if (--occ[g] == 0) lifted &= ~(1ULL << g);
                            val[g] = units[g] * (double)occ[g];
                            if (reset_wait) waiting[g] &= ~bit;
                        } else if (occ[g] >= cap) {
                            back |= bit;
                        } else {
                            occ[g]++;
                            val[g] = units[g] * (double)occ[g];
                            lifted |= 1ULL << g;
                            joined_r |= bit;
                            joined_o |= 1ULL << g;
                            if (reset_wait) waiting[g] |= bit;
                        }
                    }
                } else {
                    for (u64 m = GM; m; m &= m - 1) {
                        int r = __builtin_ctzll(m);
                        int g = tgt[r];
                        if (--occ[g] == 0) lifted &= ~(1ULL << g);
                            val[g] = units[g] * (double)occ[g];
                        if (reset_wait) waiting[g] &= ~(1ULL << r);
                    }
                    for (u64 m = AM; m; m &= m - 1) {
                        int r = __builtin_ctzll(m);
                        u64 bit = 1ULL << r;
                        int g = tgt[r];
                        if (cap > 0 && occ[g] >= cap) {
                            back |= bit;
                        } else {
                            occ[g]++;
                            val[g] = units[g] * (double)occ[g];
                            lifted |= 1ULL << g;
                            joined_r |= bit;
                            joined_o |= 1ULL << g;
                            if (reset_wait) waiting[g] |= bit;
                        }
                    }
                }
                if (GM | joined_r) dirty = 1; /* N changed */
                if (back) {
                    dT[dt & RMASK] = T + bs;
                    dM[dt++ & RMASK] = back;
                }
                if (joined_r) {
                    u64 W = joined_r;
                    if (reset_wait) { /* waiters at a joined object restart their wait */
                        for (u64 m = joined_o; m; m &= m - 1) W |= waiting[__builtin_ctzll(m)];
                        u64 moved = W & ~joined_r;
                        if (moved)
                            for (unsigned e = gh; e != gt; e++) gM[e & RMASK] &= ~moved;
                    }
                    gT[gt & RMASK] = T + w_time;
                    gM[gt++ & RMASK] = W;
                    u64 done = joined_o & bestmask;
                    for (; done; done &= done - 1) {
                        int g = __builtin_ctzll(done);
                        if (occ[g] >= n0) {
                            res_t = T + 1;
                            res_at = g;
                            break;
                        }
                    }
                    if (res_t >= 0) break;
                }
            }
        }
        if (res_t >= 0) {
            successes++;
            time_sum += res_t;
            at_sum += res_at;
        }
        fingerprint += (u64)(k + 1) * (u64)(res_t + 2) * (u64)(res_at + 2);
    }
    out->successes = successes;
    out->time_sum = time_sum;
    out->at_sum = at_sum;
    out->fingerprint = fingerprint;
}

int main(int argc, char **argv) {
    if (argc != 20) {
        fprintf(stderr, "error: limit takes 19 arguments, got %d\n", argc - 1);
        return 2;
    }
    int rule = atoi(argv[1]);
    double base[64];
    int n = 0;
    for (char *p = argv[2]; *p && n < 65;) {
        char *end;
        double v = strtod(p, &end);
        if (end == p) break;
        if (n < 64) base[n] = v;
        n++;
        p = (*end == ',') ? end + 1 : end;
    }
    int shuffled = atoi(argv[3]);
    u64 pseed = strtoull(argv[4], NULL, 10);
    i64 first = strtoll(argv[5], NULL, 10), count = strtoll(argv[6], NULL, 10);
    int robots = atoi(argv[7]);
    i64 n0 = strtoll(argv[8], NULL, 10), cap = strtoll(argv[9], NULL, 10);
    i64 s_time = strtoll(argv[10], NULL, 10), f_time = strtoll(argv[11], NULL, 10);
    i64 w_time = strtoll(argv[12], NULL, 10), b_time = strtoll(argv[13], NULL, 10);
    i64 ri = strtoll(argv[14], NULL, 10), limit = strtoll(argv[15], NULL, 10);
    double alpha = strtod(argv[16], NULL), ke_base = strtod(argv[17], NULL);
    int reset_wait = atoi(argv[18]), on_equal = atoi(argv[19]);
    if (n < 1 || n > 64 || robots < 1 || robots > 64 || rule < 0 || rule > 3) {
        fprintf(stderr, "error: limit runs 1..64 objects, 1..64 robots and rules 0..3\n");
        return 2;
    }

    struct point P = {rule, n, shuffled, robots, reset_wait, on_equal, pseed, first, count, n0, cap,
                      s_time, f_time, w_time, b_time, ri, limit, alpha, ke_base, {0}};
    memcpy(P.base, base, sizeof(double) * n);
    struct totals T;
    struct timespec t0, t1, c0, c1;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &c0);
    switch (rule * 2 + (reset_wait != 0)) {
    case 0: simulate(&P, R_RANDOM, 0, &T); break;
    case 1: simulate(&P, R_RANDOM, 1, &T); break;
    case 2: simulate(&P, R_LOCAL, 0, &T); break;
    case 3: simulate(&P, R_LOCAL, 1, &T); break;
    case 4: simulate(&P, R_EXPLORING, 0, &T); break;
    case 5: simulate(&P, R_EXPLORING, 1, &T); break;
    case 6: simulate(&P, R_RVB, 0, &T); break;
    default: simulate(&P, R_RVB, 1, &T); break;
    }
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &c1);
    clock_gettime(CLOCK_MONOTONIC, &t1);
    double secs = (double)(t1.tv_sec - t0.tv_sec) + 1e-9 * (double)(t1.tv_nsec - t0.tv_nsec);
    double cpu = (double)(c1.tv_sec - c0.tv_sec) + 1e-9 * (double)(c1.tv_nsec - c0.tv_nsec);
    printf("%lld %lld %lld %lld %llu %.9f %.9f\n", (long long)count, (long long)T.successes,
           (long long)T.time_sum, (long long)T.at_sum, (unsigned long long)T.fingerprint, secs, cpu);
    return 0;
}
