/* The packets of air in transit of a transport delay, in C: per delayed hose a first-in
 * first-out queue of packets (arrival time, the air that left end a for b, the air that left
 * end b for a), and the fixed RK4 sub-steps of a communication step that feed and drain it.
 * The same operations in the same order as pneumaroll.stepper.PneumaticStepper (_substep,
 * _pop_arrivals, mass_in_transit); physics-free: the network enters only through the kernel's
 * pr_substep, its constants, each delayed hose's end nodes and delay.
 *
 * A queue is a ring of PR_TRANSIT_CAPACITY packets, plain data inside the model's instance
 * (no allocation): a step that would put more packets in transit at once than that is refused
 * (PR_TRANSIT_FULL).  One packet leaves per sub-step and hose, so a queue
 * holds about delay / sub-step packets: 256 cover a delay of 0.25 s at sub-steps of 1 ms, or the
 * 4.1 ms of a 1.4 m hose at sub-steps of 16 us (an FMU state holds every queue whole: the
 * capacity is its size).  Reentrant: no state outside the arguments. */
#ifndef PNEUMAROLL_TRANSIT_H
#define PNEUMAROLL_TRANSIT_H

#include "controlled.h"

#define PR_TRANSIT_CAPACITY 256

typedef struct {
    double arrival; /* [s], on the FMU's clock */
    double to_b;    /* air that left end a, arriving at end b [kg] */
    double to_a;    /* air that left end b, arriving at end a [kg] */
} PrPacket;

typedef struct {
    int head, count; /* the oldest packet, and how many are in transit */
    PrPacket packets[PR_TRANSIT_CAPACITY];
} PrTransitQueue;

/* The network a step with packets in transit moves: its kernel, sizes and delayed hoses. */
typedef struct {
    PrSubstep substep;
    const double *K;
    int n_state, n_cap;
    int n_delayed;            /* delayed hoses, each with a queue */
    const int (*ends)[2];     /* per delayed hose, the capacitive node index of ends a and b */
    const double *delays;     /* per delayed hose, its delay [s] */
} PrTransitNetwork;

enum {
    PR_TRANSIT_OK = 0,
    PR_TRANSIT_FULL = 1 /* a queue would hold more than PR_TRANSIT_CAPACITY packets (*full: its hose) */
};

/* Doubles of work space pr_transit_step needs. */
#define PR_TRANSIT_WORK(n_state, n_cap, n_delayed) ((n_state) + (n_cap) + 2 * (n_delayed) + 3)

/* n fixed sub-steps of H / n from time t0 (PneumaticStepper.step with packets in transit):
 * each sub-step [t, t + h) takes the packets due before t + h (1 - PR_ARRIVAL_SLACK) as an
 * inflow of their mass over h into their end nodes, and queues the air a delayed hose's ends
 * gave off (arrival t + h / 2 + the hose's delay) when any did.  y, pj, dpj and the queues are
 * updated in place.  PR_TRANSIT_FULL: a queue was full (*full: its hose); the step is partly
 * taken and the caller puts back what pr_transit_save kept. */
int pr_transit_step(const PrTransitNetwork *net, PrTransitQueue *queues, double *y, double *pj,
                    double *dpj, const double *x0, const double *v, const double *acc,
                    double t0, double H, int n, double *work, int *full);

/* Keep the packets in transit (head, count and the packets themselves: a step's cost grows
 * with what is in transit, not with the capacity) and put them back. */
void pr_transit_save(const PrTransitQueue *queues, PrTransitQueue *saved, int n_delayed);
void pr_transit_restore(PrTransitQueue *queues, const PrTransitQueue *saved, int n_delayed);

/* The packets' masses (to_b + to_a of each, hose by hose, oldest first) into out (room for
 * n_delayed * PR_TRANSIT_CAPACITY doubles); returns their number. */
int pr_transit_masses(const PrTransitQueue *queues, int n_delayed, double *out);

/* A queue as 1 + 3 PR_TRANSIT_CAPACITY doubles: its count, then its packets oldest first
 * (arrival, to_b, to_a), zeros after the last; and back.  pr_transit_unpack checks what it is
 * given: -1 when the count is not a whole number in 0..PR_TRANSIT_CAPACITY or a packet's value
 * is not finite, the queue unchanged. */
#define PR_TRANSIT_STATE_SIZE (1 + 3 * PR_TRANSIT_CAPACITY)
void pr_transit_pack(const PrTransitQueue *queue, double *state);
int pr_transit_unpack(PrTransitQueue *queue, const double *state);

#endif
