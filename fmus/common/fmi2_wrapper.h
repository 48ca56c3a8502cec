/* hetcov agent FMUs: the interface between the shared FMI 2.0 wrapper and one model file.
 *
 * A model file (fmus/<kind>/model.c) defines `const Model MODEL` and nothing FMI-specific:
 * its variables (one table, the single source of truth for the binary AND modelDescription.xml),
 * its continuous states, and its equations. fmi2_wrapper.c turns it into a Co-Simulation
 * (fixed-step RK4) and Model Exchange FMU; describe.c prints its modelDescription.xml. A model without
 * continuous states (a controller) needs no `solver_step`: its fmi2DoStep only advances the time. */
#ifndef HETCOV_FMI2_WRAPPER_H
#define HETCOV_FMI2_WRAPPER_H

#include <stddef.h>

#define MAX_VARS 32
#define MAX_STATES 8

typedef enum { T_REAL, T_INTEGER } VarType;

typedef struct {
    const char *name;
    VarType type;
    const char *causality;    /* "parameter" | "input" | "output" | "local" */
    const char *variability;  /* "fixed" | "tunable" | "continuous" | "discrete" */
    double start;             /* start value; ignored (no start attribute) for calculated variables */
    int calculated;           /* 1: initial="calculated" (outputs, derivatives), no start value */
    int derivative_of;        /* value reference of the state this is the derivative of, or -1 */
    double min, max;          /* written only when min < max */
    const char *description;
    unsigned deps;            /* outputs: the inputs and states it depends on directly, HC_DEP(vr) | ...
                                 (ModelStructure dependencies; a host finds algebraic loops with them) */
} VarInfo;

#define HC_DEP(vr) (1u << (vr))   /* MAX_VARS <= 32: one bit per value reference */

/* v: every variable by value reference (parameters, inputs, outputs, locals; integers stored as double).
 * x: the continuous states. mem: the model's one piece of discrete memory (the held heading). */
typedef struct {
    const char *identifier;
    const char *description;
    int n_vars;
    const VarInfo *vars;
    int n_states;
    const int *state_vr;   /* value reference that mirrors state i */
    const int *deriv_vr;   /* value reference of der(state i) */
    void (*start)(const double *v, double *x, double *mem);
    void (*derivatives)(const double *v, const double *x, double *dx);
    /* fill outputs and locals of v from the inputs/parameters in v and the states x */
    void (*outputs)(double *v, const double *x, const double *mem);
    /* called after an accepted step: update mem from the current (v, x) */
    void (*update_memory)(const double *v, const double *x, double *mem);
    /* parameter check at the end of initialisation; returns NULL or an error message */
    const char *(*check)(const double *v);
} Model;

extern const Model MODEL;

/* helpers shared by the models */
#include <math.h>
#define HC_PI 3.14159265358979323846
#define HC_REST_SPEED 1e-9   /* below this speed an integrator is at rest and holds its heading */

/* angle to (-pi, pi] */
static inline double hc_wrap_angle(double a) {
    double w = remainder(a, 2.0 * HC_PI);
    return w <= -HC_PI ? w + 2.0 * HC_PI : w;
}

/* |value| <= limit; limit <= 0 means unlimited */
static inline double hc_clamp(double value, double limit) {
    if (limit <= 0.0) return value;
    return value > limit ? limit : (value < -limit ? -limit : value);
}

/* direction of travel, or `held` when (nearly) at rest */
static inline double hc_travel_heading(double vx, double vy, double held) {
    return hypot(vx, vy) > HC_REST_SPEED ? atan2(vy, vx) : held;
}

static inline const char *hc_check_solver_step(double solver_step) {
    return (solver_step > 0.0 && isfinite(solver_step)) ? NULL : "solver_step must be a positive finite number";
}

#endif
