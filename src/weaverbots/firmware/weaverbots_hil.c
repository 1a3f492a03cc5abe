/*
 * weaverbots_hil.c: the host's side of hardware in the loop (never built for a robot).
 *
 * An engine of the simulator calls these through cffi (weaverbots.engines.hil):
 * the perceived values arrive as the simulator's doubles and must be whole
 * heights; the 16-bit random numbers are the top 16 bits of the trial's own
 * SplitMix64 stream (weaverbots.rng), one 64-bit draw each, so the stream
 * advances exactly as the simulator counts draws.
 */
#include "weaverbots_hil.h"

/* The event codes of weaverbots.rules.memory (EV_START ... EV_GIVE_UP). */
#define EV_START 0
#define EV_CHOOSE 1
#define EV_JOIN 2
#define EV_FULL 3
#define EV_OTHERS_JOIN 4
#define EV_GIVE_UP 5

#define HIL_NOT_HEIGHTS (-2) /* a value that is no height 0..65535 */
#define HIL_SECTORS (-3)     /* a scan of another length than wb_params.sectors */

uint16_t wb_hil_rand16(void *ctx)
{
    uint64_t *state = (uint64_t *)ctx, z;
    *state += 0x9E3779B97F4A7C15ull;
    z = *state;
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    z ^= z >> 31;
    return (uint16_t)(z >> 48);
}

int64_t wb_hil_robot_bytes(void)
{
    return (int64_t)sizeof(wb_robot);
}

static int64_t heights_of(const wb_params *p, const double *values, int64_t n, uint16_t *h)
{
    int64_t i;
    if (n != p->sectors) {
        return HIL_SECTORS;
    }
    for (i = 0; i < n; i++) {
        if (!(values[i] >= 0.0 && values[i] <= 65535.0) || values[i] != (double)(uint16_t)values[i]) {
            return HIL_NOT_HEIGHTS;
        }
        h[i] = (uint16_t)values[i];
    }
    return 0;
}

int64_t wb_hil_choose(uint64_t params, const double *values, int64_t n, uint64_t *state, uint64_t *detail)
{
    const wb_params *p = (const wb_params *)(uintptr_t)params;
    uint16_t h[WB_MAX_SECTORS];
    wb_detail d;
    int64_t bad = heights_of(p, values, n, h), g;
    if (bad) {
        return bad;
    }
    g = wb_choose(p, 0, h, wb_hil_rand16, state, &d);
    detail[0] = d.heading;
    detail[1] = d.wait;
    return g;
}

/* m scans of n values (row by row), each with its own stream state; 0, or the first error. */
int64_t wb_hil_choose_many(uint64_t params, const double *values, int64_t m, int64_t n, uint64_t *states,
                           int64_t *targets, uint64_t *details)
{
    int64_t j;
    for (j = 0; j < m; j++) {
        targets[j] = wb_hil_choose(params, values + j * n, n, states + j, details + 2 * j);
        if (targets[j] < 0) {
            return targets[j];
        }
    }
    return 0;
}

/* One event of a rule with memory; the robot lives in its memory row. */
int64_t wb_hil_event(uint64_t params, int64_t event, double *memory, const double *values, int64_t n,
                     int64_t occupancy, uint64_t *state)
{
    const wb_params *p = (const wb_params *)(uintptr_t)params;
    wb_robot *r = (wb_robot *)(void *)memory;
    uint16_t h[WB_MAX_SECTORS];
    int64_t bad;
    switch (event) {
    case EV_START:
        wb_start(r, p);
        return 0;
    case EV_CHOOSE:
        bad = heights_of(p, values, n, h);
        return bad ? bad : (int64_t)wb_decide(r, p, h, wb_hil_rand16, state, 0);
    case EV_JOIN:
        return (int64_t)wb_arrive(r, p, (uint16_t)occupancy);
    case EV_FULL:
        wb_arrive(r, p, 0);
        return 0;
    case EV_OTHERS_JOIN:
        wb_others_joined(r, p, (uint16_t)occupancy);
        return 0;
    default:
        wb_give_up(r, p, (uint16_t)occupancy);
        return 0;
    }
}
