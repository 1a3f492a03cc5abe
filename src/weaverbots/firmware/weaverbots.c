/*
 * weaverbots.c: the controller of weaverbots.h (read docs/firmware.md beside
 * the simulator's rules/builtin.py and rules/adaptive.py: the branches and
 * the order of the draws are theirs).
 *
 * Random numbers: a draw is one 16-bit r; "uniform u on [0, 1)" is
 * r / 2^16 and "below(k)" (a tie among k) is floor(r k / 2^16), no draw when
 * k == 1.
 *
 * Fixed point (eqs. 3-5): Rv^-alpha = 2^-(alpha (log2 Vmax - log2 Vmin)),
 * with log2 and 2^-x from 257-entry tables of their curvature and linear
 * interpolation; Ke in sectors and the heading in units of 2^-32 of a
 * sector. docs/firmware.md states the error and the rounding band it makes.
 */
#include "weaverbots.h"
#include "weaverbots_config.h"

#if defined(__AVR__)
#include <avr/pgmspace.h>
#define WB_ROM PROGMEM
#define WB_READ(table, i) pgm_read_word(&(table)[i])
#else
#define WB_ROM
#define WB_READ(table, i) ((table)[i])
#endif

/* log2(1 + i/256) - i/256, times 2^16, i = 0..256 */
static const uint16_t wb_log2_curve[257] WB_ROM = WB_LOG2_CURVE;
/* 1 - x/2 - 2^-x at x = i/256, times 2^17, i = 0..256 */
static const uint16_t wb_exp2_curve[257] WB_ROM = WB_EXP2_CURVE;

#if WB_TUNE_LEN > 0
static const uint32_t wb_tune_k[WB_TUNE_LEN] = WB_TUNE_K;
static const uint8_t wb_tune_up[WB_TUNE_LEN] = WB_TUNE_UP;
static const uint8_t wb_tune_down[WB_TUNE_LEN] = WB_TUNE_DOWN;
#define WB_TUNE_TABLES wb_tune_k, wb_tune_up, wb_tune_down
#else
#define WB_TUNE_TABLES 0, 0, 0
#endif

static const wb_params wb_params_config = {
    WB_RULE, WB_FEATURES, WB_SECTORS, WB_TUNE_START,
    WB_S_TICKS, WB_F_TICKS, WB_W_TICKS, WB_B_TICKS, WB_WAIT_CAP,
    WB_ALPHA_Q16, WB_KE_Q16, WB_FAIL_Q24, WB_WAIT_Q16, WB_GAMMA_Q16,
    WB_TUNE_TABLES
};

const wb_params *wb_config(void)
{
    return &wb_params_config;
}

uint32_t wb_log2_q16(uint16_t h)
{
    uint32_t m = h, e = 15, i, w, curve;
    while (!(m & 0x8000u)) { /* normalise: m in [2^15, 2^16) */
        m <<= 1;
        e--;
    }
    m &= 0x7FFFu; /* 15 bits of fraction */
    i = m >> 7;
    w = m & 127u;
    curve = ((uint32_t)WB_READ(wb_log2_curve, i) * (128u - w) + (uint32_t)WB_READ(wb_log2_curve, i + 1) * w + 64u) >> 7;
    return (e << 16) + (m << 1) + curve;
}

uint32_t wb_exp2_neg_q16(uint32_t f)
{
    uint32_t i = f >> 8, w = f & 255u, curve;
    curve = ((uint32_t)WB_READ(wb_exp2_curve, i) * (256u - w) + (uint32_t)WB_READ(wb_exp2_curve, i + 1) * w + 128u) >> 8;
    return (131072u - f - curve + 1u) >> 1; /* 2^-x = 1 - x/2 - curve, rounded to 2^-16 */
}

/* floor(a b / 2^24) for a < 2^39, b < 2^48, exactly, without overflow. */
static uint64_t mul_q24(uint64_t a, uint64_t b)
{
    return a * (b >> 24) + ((a * (b & 0xFFFFFFu)) >> 24);
}

static uint8_t below(uint16_t k, wb_rand16 rand, void *ctx)
{
    if (k <= 1u) {
        return 0;
    }
    return (uint8_t)(((uint32_t)rand(ctx) * k) >> 16);
}

/* The j-th sector (in index order) of height value. */
static uint8_t nth(const uint16_t *h, uint8_t n, uint16_t value, uint8_t j)
{
    uint8_t i;
    for (i = 0; i < n; i++) {
        if (h[i] == value) {
            if (j == 0) {
                return i;
            }
            j--;
        }
    }
    return 0; /* not reached: j is below the count */
}

/* The scan's summary: P is the lifted sectors. */
typedef struct {
    uint16_t vmax, vmin;     /* over P */
    uint8_t lifted, at_max;  /* |P|, sectors at vmax (among P) */
} scan;

static scan summarise(const uint16_t *h, uint8_t n)
{
    scan s = {0, 0xFFFFu, 0, 0};
    uint8_t i;
    for (i = 0; i < n; i++) {
        if (h[i] == 0) {
            continue;
        }
        s.lifted++;
        if (h[i] > s.vmax) {
            s.vmax = h[i];
            s.at_max = 1;
        } else if (h[i] == s.vmax) {
            s.at_max++;
        }
        if (h[i] < s.vmin) {
            s.vmin = h[i];
        }
    }
    return s;
}

/* The largest height, ties uniformly (one draw among k > 1). */
static uint8_t best(const uint16_t *h, uint8_t n, const scan *s, wb_rand16 rand, void *ctx)
{
    return nth(h, n, s->vmax, below(s->at_max, rand, ctx));
}

/* Uniformly among the unlifted sectors; any sector if none is unlifted. */
static uint8_t random_unlifted(const uint16_t *h, uint8_t n, const scan *s, wb_rand16 rand, void *ctx)
{
    if (s->lifted == n) {
        return below(n, rand, ctx);
    }
    return nth(h, n, 0, below((uint16_t)(n - s->lifted), rand, ctx));
}

/* eq. 4 in sectors, times 2^32: KeBase N/360 Rv^-alpha, times the robot's scale, at most N/2 (180 degrees). */
static uint64_t exploration(const wb_params *p, const wb_robot *r, const scan *s)
{
    uint32_t d = wb_log2_q16(s->vmax) - wb_log2_q16(s->vmin);
    uint32_t y = (uint32_t)(((uint64_t)p->alpha_q16 * d) >> 16); /* alpha log2 Rv */
    uint32_t whole = y >> 16;
    uint64_t cap = (uint64_t)p->sectors << 31, ke;
    if (whole > 40u) {
        return 0;
    }
    ke = ((uint64_t)p->ke_q16 * wb_exp2_neg_q16(y & 0xFFFFu)) >> whole;
    if (r != 0 && (p->features & WB_SELFTUNE)) {
        ke = mul_q24(ke, p->tune_k[r->tune]);
        if (ke > cap) {
            ke = cap;
        }
    }
    if (r != 0 && (p->features & WB_FAILURES)) {
        ke = mul_q24(ke, (1ull << 24) + (uint64_t)p->fail_q24 * r->fails);
    }
    return ke > cap ? cap : ke;
}

/* The value-dependent wait for target g: max(1, round(w_time wait_base s^gamma)), s = V_g / Vmin. */
static uint16_t wait_for(const wb_params *p, const uint16_t *h, const scan *s, uint8_t g, wb_detail *detail)
{
    uint32_t y = 0, whole, frac;
    uint64_t x, cap = (uint64_t)p->wait_cap << 32;
    if (h[g] > 0) {
        y = (uint32_t)(((uint64_t)p->gamma_q16 * (wb_log2_q16(h[g]) - wb_log2_q16(s->vmin))) >> 16);
    }
    whole = y >> 16;
    frac = y & 0xFFFFu;
    x = (uint64_t)p->wait_q16 * (frac ? 2u * wb_exp2_neg_q16(65536u - frac) : 65536u); /* 2^frac */
    if (whole >= 32u || (x >> (63u - whole)) != 0) {
        x = cap; /* past any wait the cap allows */
    } else {
        x <<= whole;
    }
    if (detail != 0) {
        detail->wait = x;
    }
    if (x >= cap) {
        return p->wait_cap;
    }
    x = (x + (1ull << 31)) >> 32;
    return x < 1u ? 1u : (uint16_t)x;
}

uint8_t wb_choose(const wb_params *p, wb_robot *r, const uint16_t *h, wb_rand16 rand, void *ctx, wb_detail *detail)
{
    uint8_t n = p->sectors, g;
    scan s = summarise(h, n);
    int distinct = s.lifted >= 2 && s.vmax > s.vmin; /* Fig. 3: a lower value is seen too */
    if (detail != 0) {
        detail->heading = 0;
        detail->wait = 0;
    }
    if (p->rule == WB_RANDOM) {
        g = below(n, rand, ctx);
    } else if (p->rule == WB_LOCAL) {
        g = s.lifted ? best(h, n, &s, rand, ctx) : below(n, rand, ctx);
    } else if (p->rule == WB_EXPLORING) {
        g = distinct ? best(h, n, &s, rand, ctx) : random_unlifted(h, n, &s, rand, ctx);
    } else if (!distinct && !((p->features & WB_ON_EQUAL) && s.lifted >= 2)) {
        g = random_unlifted(h, n, &s, rand, ctx); /* rvb, step 1 as exploring */
    } else {
        uint8_t b = best(h, n, &s, rand, ctx);     /* 1. the best object, tie first */
        uint64_t ke = exploration(p, r, &s);      /* 2.-3. eqs. 3-4 */
        uint32_t u2 = 2u * rand(ctx);             /* 4. eq. 5: theta_e = Ke (2u - 1) */
        uint64_t heading = ((uint64_t)(b + n) << 32) + (1ull << 31) - ke + ((ke * u2) >> 16);
        if (detail != 0) {
            detail->heading = heading;
        }
        uint32_t k = (uint32_t)(heading >> 32);   /* 5. the nearest object: k in [b + n/2, b + 3n/2] */
        while (k >= n) {
            k -= n;
        }
        g = (uint8_t)k;
    }
    if (r != 0 && (p->features & WB_WAIT)) {
        r->next_wait = wait_for(p, h, &s, g, detail);
    }
    return g;
}

void wb_start(wb_robot *r, const wb_params *p)
{
    r->state = WB_S;
    r->target = WB_NO_TARGET;
    r->timer = 0;
    r->wait = p->w_ticks;
    r->next_wait = p->w_ticks;
    r->fails = 0;
    r->tune = p->tune_start;
    r->company = 0;
}

static void enter(wb_robot *r, uint8_t state)
{
    r->state = state;
    r->timer = 0;
}

uint8_t wb_tick(wb_robot *r, const wb_params *p)
{
    uint16_t lasts;
    r->timer++;
    switch (r->state) {
    case WB_S:
        lasts = p->s_ticks;
        break;
    case WB_F:
        lasts = p->f_ticks;
        break;
    case WB_W:
        lasts = r->wait;
        break;
    default:
        lasts = p->b_ticks;
        break;
    }
    if (r->timer < lasts) {
        return WB_NOTHING;
    }
    switch (r->state) {
    case WB_S:
        return WB_DECIDE;
    case WB_F:
        return WB_ARRIVE;
    case WB_W:
        return WB_GIVE_UP;
    default:
        r->target = WB_NO_TARGET;
        enter(r, WB_S);
        return WB_HOME;
    }
}

uint8_t wb_decide(wb_robot *r, const wb_params *p, const uint16_t *heights, wb_rand16 rand, void *ctx,
                  wb_detail *detail)
{
    r->target = wb_choose(p, r, heights, rand, ctx, detail);
    enter(r, WB_F);
    return r->target;
}

uint16_t wb_arrive(wb_robot *r, const wb_params *p, uint16_t occupancy)
{
    if (occupancy == 0) { /* full: turn back */
        enter(r, WB_B);
        return 0;
    }
    enter(r, WB_W);
    r->company = occupancy > 1u;
    if (r->company) {
        r->fails = 0;
    }
    r->wait = (p->features & WB_WAIT) ? r->next_wait : p->w_ticks;
    return r->wait;
}

void wb_others_joined(wb_robot *r, const wb_params *p, uint16_t occupancy)
{
    (void)occupancy; /* the rules here need only that someone came */
    if (p->features & WB_RESET_WAIT) {
        r->timer = 0;
    }
    if (!r->company && (p->features & WB_SELFTUNE)) {
        r->tune = p->tune_down[r->tune];
    }
    r->company = 1;
    r->fails = 0;
}

void wb_give_up(wb_robot *r, const wb_params *p, uint16_t occupancy)
{
    if (occupancy == 1u && !r->company) { /* a wait that ended alone */
        if (r->fails < 0xFFFFu) {
            r->fails++;
        }
        if (p->features & WB_SELFTUNE) {
            r->tune = p->tune_up[r->tune];
        }
    }
    enter(r, WB_B);
}
