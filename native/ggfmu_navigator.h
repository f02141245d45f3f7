/* GGNavigator's core (ggnav_core.h) in the FMU layer, for every model that carries it:
 * GGNavigator (ggnav_fmu.c) and GGAidedNavigator (ggaided_fmu.c, the navigator under
 * the filter). The checks of a step, and the navigator's fields of the FMU state
 * (docs/fmu_state.md, "Native GGNavigator") with their validation, written once.
 */
#ifndef GGFMU_NAVIGATOR_H
#define GGFMU_NAVIGATOR_H

#include "ggfmu.h"
#include "ggnav_core.h"

/* The navigator's blob fields, in this order, after the common ones. */
enum { GG_F_K = GG_NCOMMON_FIELDS, GG_F_H, GG_F_X, GG_F_LO, GG_F_HIST, GG_F_START, GG_F_REPORT,
       GG_F_U, GG_NNAV_FIELDS };
#define GG_NAVIGATOR_FIELDS                                                                \
    {"k", 'i'}, {"h", 'f'}, {"x", 'f'}, {"lo", 'f'}, {"hist", 'f'}, {"start", 'f'},        \
    {"report", 'f'}, {"u", 'f'}

/* doStep's checks for a navigator whose fixed step is `fixed` (0 before its first):
 * h positive and finite, then h within 1e-9 of the fixed step taken as it (rounding in
 * the host's step arithmetic), then t the instance's time. 1, or the Discard logged
 * and 0. */
int gg_navigator_may_step(gg_instance *g, const char *fn, double t, double *h, double fixed);

/* Write the navigator's fields. */
void gg_navigator_write(ggfmu_writer *w, const ggnav_state *nav);

/* Read the sample count k: one value, 0 unless running, at most 2^53. */
int gg_navigator_read_k(ggfmu_reader *r, const uint32_t count[], const unsigned char *const data[],
                        int running, long long *k);
/* Read the other fields into nav (nav->k set), as many as k says; h positive. */
int gg_navigator_read(ggfmu_reader *r, const uint32_t count[], const unsigned char *const data[],
                      ggnav_state *nav);
/* A running navigator read from a blob: its report what its own samples, committed
 * state and history give, and its time t0 + t finite. */
int gg_navigator_check_running(ggfmu_reader *r, const ggnav_state *nav, double t0);
/* Before initialization there is no navigator: no report. */
int gg_navigator_check_none(ggfmu_reader *r, const ggnav_state *nav);

#endif
