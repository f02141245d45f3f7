/* GGNavigator's core in the FMU layer (see ggfmu_navigator.h). */
#include "ggfmu_navigator.h"

#include <math.h>
#include <string.h>

#define NS GGNAV_STATE_SIZE
#define ND GGNAV_DECODED_SIZE
#define ORDER GGNAV_ORDER

int gg_navigator_may_step(gg_instance *g, const char *fn, double t, double *h, double fixed)
{
    char a[32], b[32];
    if (!(*h > 0.0 && isfinite(*h))) {
        gg_format_double(t, a, sizeof a);
        gg_format_double(*h, b, sizeof b);
        gg_log(g, GG_DISCARD, "%s(t=%s s): step size %s s must be positive and finite; "
               "step refused, state unchanged", fn, a, b);
        return 0;
    }
    if (fixed != 0.0 && *h != fixed && fabs(*h - fixed) <= 1e-9 * fixed)
        *h = fixed;
    return gg_on_time(g, fn, t, *h);
}

void gg_navigator_write(ggfmu_writer *w, const ggnav_state *nav)
{
    const long long k = nav->k;
    const int multistep = k >= ORDER;
    ggfmu_put_field(w, GG_F_K, 1, &k);
    ggfmu_put_field(w, GG_F_H, k >= 1, &nav->h);
    ggfmu_put_field(w, GG_F_X, multistep ? NS : 0, nav->x);
    ggfmu_put_field(w, GG_F_LO, multistep ? NS : 0, nav->lo);
    ggfmu_put_field(w, GG_F_HIST, multistep ? ORDER * NS : 0, nav->hist);
    ggfmu_put_field(w, GG_F_START, multistep ? 0 : (uint32_t)(k * ND), nav->start);
    ggfmu_put_field(w, GG_F_REPORT, NS, nav->report);
    ggfmu_put_field(w, GG_F_U, k >= 1 ? ND : 0, nav->u);
}

int gg_navigator_read_k(ggfmu_reader *r, const uint32_t count[], const unsigned char *const data[],
                        int running, long long *k)
{
    if (count[GG_F_K] != 1)
        return ggfmu_fail(r, "%s", "the field \"k\" must hold one value");
    memcpy(k, data[GG_F_K], 8);
    if (*k < 0 || (!running && *k != 0) || *k > (1LL << 53))
        return ggfmu_fail(r, "%s", "the sample count k is out of range for the mode");
    return 1;
}

int gg_navigator_read(ggfmu_reader *r, const uint32_t count[], const unsigned char *const data[],
                      ggnav_state *nav)
{
    const long long k = nav->k;
    const int multistep = k >= ORDER;
    if (!ggfmu_get_doubles(r, GG_F_H, count[GG_F_H], data[GG_F_H], &nav->h, k >= 1, 1)
        || !ggfmu_get_doubles(r, GG_F_X, count[GG_F_X], data[GG_F_X], nav->x,
                              multistep ? NS : 0, 1)
        || !ggfmu_get_doubles(r, GG_F_LO, count[GG_F_LO], data[GG_F_LO], nav->lo,
                              multistep ? NS : 0, 1)
        || !ggfmu_get_doubles(r, GG_F_HIST, count[GG_F_HIST], data[GG_F_HIST], nav->hist[0],
                              multistep ? ORDER * NS : 0, 1)
        || !ggfmu_get_doubles(r, GG_F_START, count[GG_F_START], data[GG_F_START],
                              nav->start[0], multistep ? 0 : (uint32_t)(k * ND), 1)
        || !ggfmu_get_doubles(r, GG_F_REPORT, count[GG_F_REPORT], data[GG_F_REPORT],
                              nav->report, NS, 1)
        || !ggfmu_get_doubles(r, GG_F_U, count[GG_F_U], data[GG_F_U], nav->u,
                              k >= 1 ? ND : 0, 1))
        return 0;
    if (k >= 1 && !(nav->h > 0.0))
        return ggfmu_fail(r, "%s", "the step h must be positive");
    return 1;
}

int gg_navigator_check_running(ggfmu_reader *r, const ggnav_state *nav, double t0)
{
    if (!ggnav_consistent(nav))
        return ggfmu_fail(r, "%s", "its report is not what its own samples, committed state "
                          "and history give");
    if (!isfinite(t0 + ggnav_time(nav)))
        return ggfmu_fail(r, "%s", "its time is not finite");
    return 1;
}

int gg_navigator_check_none(ggfmu_reader *r, const ggnav_state *nav)
{
    int i;
    for (i = 0; i < NS; i++)
        if (nav->report[i] != 0.0)
            return ggfmu_fail(r, "%s", "a navigator report in a state before initialization");
    return 1;
}
