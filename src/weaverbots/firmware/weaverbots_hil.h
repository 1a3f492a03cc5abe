/*
 * weaverbots_hil.h: the host's side of hardware in the loop (weaverbots_hil.c),
 * which weaverbots.engines.hil declares to cffi from this file and weaverbots.h.
 */
#ifndef WEAVERBOTS_HIL_H
#define WEAVERBOTS_HIL_H

#include "weaverbots.h"

/* One decision of a rule without memory on the simulator's values (doubles that
 * must be whole heights); params is the address of a wb_params; the 16-bit
 * numbers come from the SplitMix64 stream state. detail gets the heading and wait. */
int64_t wb_hil_choose(uint64_t params, const double *values, int64_t n, uint64_t *state, uint64_t *detail);
/* m such decisions, row by row, each with its own state; 0 or the first error. */
int64_t wb_hil_choose_many(uint64_t params, const double *values, int64_t m, int64_t n, uint64_t *states,
                           int64_t *targets, uint64_t *details);
/* One event (weaverbots.rules.memory's EV_*) of a rule with memory; the robot lives in memory. */
int64_t wb_hil_event(uint64_t params, int64_t event, double *memory, const double *values, int64_t n,
                     int64_t occupancy, uint64_t *state);
/* The simulator's stream as a 16-bit timer: the top 16 bits of one SplitMix64 draw. */
uint16_t wb_hil_rand16(void *ctx);
/* sizeof(wb_robot). */
int64_t wb_hil_robot_bytes(void);

#endif /* WEAVERBOTS_HIL_H */
