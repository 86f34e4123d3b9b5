/* The packets of air in transit (see transit.h), operation for operation as
 * pneumaroll.stepper.PneumaticStepper moves them (tests/test_native_stepping.py). */
#include "transit.h"

#include <math.h>
#include <string.h>

#include "substep_constants.h"

static PrPacket *packet(PrTransitQueue *q, int k)
{
    return &q->packets[(q->head + k) % PR_TRANSIT_CAPACITY];
}

/* PneumaticStepper._pop_arrivals: the inflow per capacitive node over [t, t + h) from the
 * packets due then, taken out of their queues. */
static void pop_arrivals(const PrTransitNetwork *net, PrTransitQueue *queues, double t, double h,
                         double *arrivals)
{
    const double horizon = t + h * (1.0 - PR_ARRIVAL_SLACK);
    for (int i = 0; i < net->n_cap; i++)
        arrivals[i] = 0.0;
    for (int k = 0; k < net->n_delayed; k++) {
        PrTransitQueue *q = &queues[k];
        const int ia = net->ends[k][0], ib = net->ends[k][1];
        while (q->count > 0 && q->packets[q->head].arrival < horizon) {
            const PrPacket *p = &q->packets[q->head];
            arrivals[ib] += p->to_b / h;
            arrivals[ia] += p->to_a / h;
            q->head = (q->head + 1) % PR_TRANSIT_CAPACITY;
            q->count--;
        }
    }
}

/* PneumaticStepper._substep with packets in transit: one sub-step of h at time t, s0 into the
 * step. */
static int substep(const PrTransitNetwork *net, PrTransitQueue *queues, double *y, double *pj,
                   double *dpj, const double *x0, const double *v, const double *acc, double t,
                   double s0, double h, double *work, int *full)
{
    double *arrivals = work, *y_new = arrivals + net->n_cap, *departures = y_new + net->n_state;
    pop_arrivals(net, queues, t, h, arrivals);
    const int wrote = net->substep(net->K, y, x0, v, acc, s0, h, arrivals, pj, dpj, y_new,
                                   departures);
    memcpy(y, y_new, (size_t)net->n_state * sizeof(double));
    if (!wrote)
        return PR_TRANSIT_OK;
    for (int k = 0; k < net->n_delayed; k++) {
        const double from_a = departures[2 * k], from_b = departures[2 * k + 1];
        if (!(from_a != 0.0 || from_b != 0.0))
            continue;
        PrTransitQueue *q = &queues[k];
        if (q->count == PR_TRANSIT_CAPACITY) {
            *full = k;
            return PR_TRANSIT_FULL;
        }
        PrPacket *p = packet(q, q->count);
        p->arrival = t + 0.5 * h + net->delays[k];
        p->to_b = from_a;
        p->to_a = from_b;
        q->count++;
    }
    return PR_TRANSIT_OK;
}

int pr_transit_step(const PrTransitNetwork *net, PrTransitQueue *queues, double *y, double *pj,
                    double *dpj, const double *x0, const double *v, const double *acc,
                    double t0, double H, int n, double *work, int *full)
{
    const double h = H / (double)n;
    for (int i = 0; i < n; i++) {
        const int status = substep(net, queues, y, pj, dpj, x0, v, acc, t0 + (double)i * h,
                                   (double)i * h, h, work, full);
        if (status != PR_TRANSIT_OK)
            return status;
    }
    return PR_TRANSIT_OK;
}

/* Head, count and the live packets of a queue, into the same slots of another. */
static void copy_live(const PrTransitQueue *from, PrTransitQueue *to)
{
    to->head = from->head;
    to->count = from->count;
    for (int i = 0; i < from->count; i++) {
        const int slot = (from->head + i) % PR_TRANSIT_CAPACITY;
        to->packets[slot] = from->packets[slot];
    }
}

void pr_transit_save(const PrTransitQueue *queues, PrTransitQueue *saved, int n_delayed)
{
    for (int k = 0; k < n_delayed; k++)
        copy_live(&queues[k], &saved[k]);
}

void pr_transit_restore(PrTransitQueue *queues, const PrTransitQueue *saved, int n_delayed)
{
    for (int k = 0; k < n_delayed; k++)
        copy_live(&saved[k], &queues[k]);
}

int pr_transit_masses(const PrTransitQueue *queues, int n_delayed, double *out)
{
    int m = 0;
    for (int k = 0; k < n_delayed; k++)
        for (int i = 0; i < queues[k].count; i++) {
            const PrPacket *p = &queues[k].packets[(queues[k].head + i) % PR_TRANSIT_CAPACITY];
            out[m++] = p->to_b + p->to_a;
        }
    return m;
}

void pr_transit_pack(const PrTransitQueue *queue, double *state)
{
    memset(state, 0, PR_TRANSIT_STATE_SIZE * sizeof(double));
    state[0] = (double)queue->count;
    for (int i = 0; i < queue->count; i++) {
        const PrPacket *p = &queue->packets[(queue->head + i) % PR_TRANSIT_CAPACITY];
        state[1 + 3 * i] = p->arrival;
        state[2 + 3 * i] = p->to_b;
        state[3 + 3 * i] = p->to_a;
    }
}

int pr_transit_unpack(PrTransitQueue *queue, const double *state)
{
    const double count = state[0];
    if (!(count >= 0.0 && count <= PR_TRANSIT_CAPACITY && count == floor(count)))
        return -1;
    for (int i = 0; i < 3 * (int)count; i++)
        if (!isfinite(state[1 + i]))
            return -1;
    queue->head = 0;
    queue->count = (int)count;
    for (int i = 0; i < queue->count; i++) {
        queue->packets[i].arrival = state[1 + 3 * i];
        queue->packets[i].to_b = state[2 + 3 * i];
        queue->packets[i].to_a = state[3 + 3 * i];
    }
    return 0;
}
