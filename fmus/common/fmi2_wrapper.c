/* Shared FMI 2.0 wrapper of the hetcov agent FMUs: all 44 FMI 2.0 functions, Co-Simulation and
 * Model Exchange in one binary, around one model file (see fmi2_wrapper.h).
 * Co-Simulation integrates with fixed-step RK4 of size `solver_step`; a communication step that is not
 * a multiple of it ends with one shorter substep, and the FMU time after fmi2DoStep is exactly
 * currentCommunicationPoint + communicationStepSize (no accumulated increments). Inputs are held
 * constant over a step (zero-order hold). */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "fmi2_wrapper.h"

typedef enum { PH_INSTANTIATED, PH_INIT, PH_STEP, PH_EVENT, PH_CONTINUOUS, PH_TERMINATED, PH_ERROR } Phase;

/* everything fmi2GetFMUstate saves */
typedef struct {
    double v[MAX_VARS];
    double x[MAX_STATES];
    double mem;
    double time;
    int phase;
} State;

typedef struct {
    State s;
    int dirty;              /* outputs in s.v are stale */
    fmi2Type type;
    char *name;
    fmi2CallbackFunctions cb;
    fmi2Boolean logging;
    int solver_step_vr;
} Instance;

#define SERIAL_MAGIC 0x68657463u  /* "hetc" */

static void logmsg(const Instance *m, fmi2Status status, const char *category, const char *fmt, ...) {
    char buf[512];
    va_list ap;
    if (!m || !m->cb.logger) return;
    if (status == fmi2OK && !m->logging) return;
    va_start(ap, fmt);
    vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    m->cb.logger(m->cb.componentEnvironment, m->name, status, category, buf);
}

static fmi2Status fail(Instance *m, const char *func, const char *message) {
    logmsg(m, fmi2Error, "logStatusError", "%s: %s", func, message);
    return fmi2Error;
}

static fmi2Status unsupported(fmi2Component c, const char *func) {
    return fail((Instance *)c, func, "not supported by this FMU");
}

static void set_start_values(Instance *m) {
    int i;
    memset(&m->s, 0, sizeof m->s);
    for (i = 0; i < MODEL.n_vars; i++) m->s.v[i] = MODEL.vars[i].calculated ? 0.0 : MODEL.vars[i].start;
    m->s.phase = PH_INSTANTIATED;
    m->dirty = 1;
}

/* bring the outputs (and, before initialisation is over, the start states) up to date */
static void refresh(Instance *m) {
    if (!m->dirty) return;
    if (m->s.phase == PH_INSTANTIATED || m->s.phase == PH_INIT) MODEL.start(m->s.v, m->s.x, &m->s.mem);
    MODEL.outputs(m->s.v, m->s.x, &m->s.mem);
    m->dirty = 0;
}

static int states_finite(const Instance *m) {
    int i;
    for (i = 0; i < MODEL.n_states; i++)
        if (!isfinite(m->s.x[i])) return 0;
    return 1;
}

static void rk4(Instance *m, double dt) {
    double k1[MAX_STATES], k2[MAX_STATES], k3[MAX_STATES], k4[MAX_STATES], xt[MAX_STATES];
    const int n = MODEL.n_states;
    double *x = m->s.x;
    int i;
    MODEL.derivatives(m->s.v, x, k1);
    for (i = 0; i < n; i++) xt[i] = x[i] + 0.5 * dt * k1[i];
    MODEL.derivatives(m->s.v, xt, k2);
    for (i = 0; i < n; i++) xt[i] = x[i] + 0.5 * dt * k2[i];
    MODEL.derivatives(m->s.v, xt, k3);
    for (i = 0; i < n; i++) xt[i] = x[i] + dt * k3[i];
    MODEL.derivatives(m->s.v, xt, k4);
    for (i = 0; i < n; i++) x[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
}

#define CHECK_INSTANCE(func)                                  \
    Instance *m = (Instance *)c;                              \
    if (!m) return fmi2Error;                                 \
    if (m->s.phase == PH_ERROR) return fail(m, func, "the instance is in the error state")

#define CHECK_VR(func, vr, want_type)                                                       \
    do {                                                                                    \
        if ((vr) >= (fmi2ValueReference)MODEL.n_vars) {                                     \
            logmsg(m, fmi2Error, "logStatusError", "%s: unknown value reference %u", func, \
                   (unsigned)(vr));                                                         \
            return fmi2Error;                                                               \
        }                                                                                   \
        if (MODEL.vars[vr].type != (want_type)) {                                           \
            logmsg(m, fmi2Error, "logStatusError", "%s: variable %s has another type", func, \
                   MODEL.vars[vr].name);                                                    \
            return fmi2Error;                                                               \
        }                                                                                   \
    } while (0)

/* ---------------------------------------------------------------- inquiry, logging, life cycle */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    Instance *m = (Instance *)c;
    (void)nCategories;
    (void)categories;
    if (!m) return fmi2Error;
    m->logging = loggingOn;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    Instance *m;
    int i;
    (void)fmuResourceLocation;
    (void)visible;
    if (!functions) return NULL;
    m = (Instance *)calloc(1, sizeof *m);
    if (!m) return NULL;
    m->cb = *functions;
    m->logging = loggingOn;
    m->type = fmuType;
    m->name = (char *)malloc(strlen(instanceName ? instanceName : "") + 1);
    if (!m->name) {
        free(m);
        return NULL;
    }
    strcpy(m->name, instanceName ? instanceName : "");
#ifdef MODEL_GUID
    if (!fmuGUID || strcmp(fmuGUID, MODEL_GUID) != 0) {
        logmsg(m, fmi2Error, "logStatusError", "fmi2Instantiate: GUID %s does not match this binary (%s)",
               fmuGUID ? fmuGUID : "(null)", MODEL_GUID);
        free(m->name);
        free(m);
        return NULL;
    }
#else
    (void)fmuGUID;
#endif
    if (fmuType != fmi2CoSimulation && fmuType != fmi2ModelExchange) {
        logmsg(m, fmi2Error, "logStatusError", "fmi2Instantiate: unknown FMU type");
        free(m->name);
        free(m);
        return NULL;
    }
    m->solver_step_vr = -1;
    for (i = 0; i < MODEL.n_vars; i++)
        if (strcmp(MODEL.vars[i].name, "solver_step") == 0) m->solver_step_vr = i;
    set_start_values(m);
    logmsg(m, fmi2OK, "logEvents", "fmi2Instantiate: %s as %s", MODEL.identifier,
           fmuType == fmi2CoSimulation ? "Co-Simulation" : "Model Exchange");
    return m;
}

void fmi2FreeInstance(fmi2Component c) {
    Instance *m = (Instance *)c;
    if (!m) return;
    free(m->name);
    free(m);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    CHECK_INSTANCE("fmi2SetupExperiment");
    (void)toleranceDefined;
    (void)tolerance;
    (void)stopTimeDefined;
    (void)stopTime;
    if (m->s.phase != PH_INSTANTIATED) return fail(m, "fmi2SetupExperiment", "only allowed after fmi2Instantiate");
    if (!isfinite(startTime)) return fail(m, "fmi2SetupExperiment", "startTime must be finite");
    m->s.time = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    CHECK_INSTANCE("fmi2EnterInitializationMode");
    if (m->s.phase != PH_INSTANTIATED) return fail(m, "fmi2EnterInitializationMode", "only allowed after fmi2Instantiate");
    m->s.phase = PH_INIT;
    m->dirty = 1;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    const char *problem;
    int i;
    CHECK_INSTANCE("fmi2ExitInitializationMode");
    if (m->s.phase != PH_INIT) return fail(m, "fmi2ExitInitializationMode", "not in initialization mode");
    for (i = 0; i < MODEL.n_vars; i++) {
        const VarInfo *var = &MODEL.vars[i];
        if (!var->calculated && !isfinite(m->s.v[i])) {
            logmsg(m, fmi2Error, "logStatusError", "fmi2ExitInitializationMode: %s is not finite", var->name);
            m->s.phase = PH_ERROR;
            return fmi2Error;
        }
    }
    problem = MODEL.check(m->s.v);
    if (problem) {
        m->s.phase = PH_ERROR;
        return fail(m, "fmi2ExitInitializationMode", problem);
    }
    m->dirty = 1;
    refresh(m);  /* start states from the final parameters; outputs valid from here on */
    m->s.phase = m->type == fmi2CoSimulation ? PH_STEP : PH_EVENT;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c) {
    CHECK_INSTANCE("fmi2Terminate");
    m->s.phase = PH_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c) {
    Instance *m = (Instance *)c;
    if (!m) return fmi2Error;
    set_start_values(m);
    return fmi2OK;
}

/* ---------------------------------------------------------------- getting and setting values */

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    size_t i;
    CHECK_INSTANCE("fmi2GetReal");
    if (nvr > 0 && (!vr || !value)) return fail(m, "fmi2GetReal", "null argument");
    refresh(m);
    for (i = 0; i < nvr; i++) {
        CHECK_VR("fmi2GetReal", vr[i], T_REAL);
        value[i] = m->s.v[vr[i]];
    }
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[]) {
    size_t i;
    CHECK_INSTANCE("fmi2GetInteger");
    if (nvr > 0 && (!vr || !value)) return fail(m, "fmi2GetInteger", "null argument");
    for (i = 0; i < nvr; i++) {
        CHECK_VR("fmi2GetInteger", vr[i], T_INTEGER);
        value[i] = (fmi2Integer)m->s.v[vr[i]];
    }
    return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[]) {
    CHECK_INSTANCE("fmi2GetBoolean");
    (void)vr;
    (void)value;
    return nvr == 0 ? fmi2OK : fail(m, "fmi2GetBoolean", "this FMU has no Boolean variables");
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[]) {
    CHECK_INSTANCE("fmi2GetString");
    (void)vr;
    (void)value;
    return nvr == 0 ? fmi2OK : fail(m, "fmi2GetString", "this FMU has no String variables");
}

static fmi2Status check_settable(Instance *m, const char *func, fmi2ValueReference vr) {
    const VarInfo *var = &MODEL.vars[vr];
    if (strcmp(var->causality, "input") == 0) {
        if (m->s.phase == PH_TERMINATED) return fail(m, func, "the instance is terminated");
        return fmi2OK;
    }
    if (strcmp(var->causality, "parameter") == 0) {
        if (m->s.phase == PH_INSTANTIATED || m->s.phase == PH_INIT) return fmi2OK;
        logmsg(m, fmi2Error, "logStatusError", "%s: parameter %s can only be set before the end of initialization",
               func, var->name);
        return fmi2Error;
    }
    logmsg(m, fmi2Error, "logStatusError", "%s: %s is an %s and cannot be set", func, var->name, var->causality);
    return fmi2Error;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
    size_t i;
    CHECK_INSTANCE("fmi2SetReal");
    if (nvr > 0 && (!vr || !value)) return fail(m, "fmi2SetReal", "null argument");
    for (i = 0; i < nvr; i++) {
        CHECK_VR("fmi2SetReal", vr[i], T_REAL);
        if (check_settable(m, "fmi2SetReal", vr[i]) != fmi2OK) return fmi2Error;
        if (!isfinite(value[i])) {
            logmsg(m, fmi2Error, "logStatusError", "fmi2SetReal: %s must be finite", MODEL.vars[vr[i]].name);
            return fmi2Error;
        }
        m->s.v[vr[i]] = value[i];
    }
    if (nvr > 0) m->dirty = 1;
    return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[]) {
    size_t i;
    CHECK_INSTANCE("fmi2SetInteger");
    if (nvr > 0 && (!vr || !value)) return fail(m, "fmi2SetInteger", "null argument");
    for (i = 0; i < nvr; i++) {
        const VarInfo *var;
        CHECK_VR("fmi2SetInteger", vr[i], T_INTEGER);
        if (check_settable(m, "fmi2SetInteger", vr[i]) != fmi2OK) return fmi2Error;
        var = &MODEL.vars[vr[i]];
        if (var->min < var->max && (value[i] < var->min || value[i] > var->max)) {
            logmsg(m, fmi2Error, "logStatusError", "fmi2SetInteger: %s = %d is out of range [%g, %g]",
                   var->name, (int)value[i], var->min, var->max);
            return fmi2Error;
        }
        m->s.v[vr[i]] = (double)value[i];
    }
    if (nvr > 0) m->dirty = 1;
    return fmi2OK;
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[]) {
    CHECK_INSTANCE("fmi2SetBoolean");
    (void)vr;
    (void)value;
    return nvr == 0 ? fmi2OK : fail(m, "fmi2SetBoolean", "this FMU has no Boolean variables");
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[]) {
    CHECK_INSTANCE("fmi2SetString");
    (void)vr;
    (void)value;
    return nvr == 0 ? fmi2OK : fail(m, "fmi2SetString", "this FMU has no String variables");
}

/* ---------------------------------------------------------------- FMU state */

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    CHECK_INSTANCE("fmi2GetFMUstate");
    if (!FMUstate) return fail(m, "fmi2GetFMUstate", "null argument");
    if (!*FMUstate) {
        *FMUstate = malloc(sizeof(State));
        if (!*FMUstate) return fail(m, "fmi2GetFMUstate", "out of memory");
    }
    memcpy(*FMUstate, &m->s, sizeof(State));
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) {
    CHECK_INSTANCE("fmi2SetFMUstate");
    if (!FMUstate) return fail(m, "fmi2SetFMUstate", "null state");
    memcpy(&m->s, FMUstate, sizeof(State));
    m->dirty = 1;
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    (void)c;
    if (FMUstate) {
        free(*FMUstate);
        *FMUstate = NULL;
    }
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size) {
    CHECK_INSTANCE("fmi2SerializedFMUstateSize");
    (void)FMUstate;
    if (!size) return fail(m, "fmi2SerializedFMUstateSize", "null argument");
    *size = sizeof(unsigned) + sizeof(State);
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[], size_t size) {
    unsigned magic = SERIAL_MAGIC;
    CHECK_INSTANCE("fmi2SerializeFMUstate");
    if (!FMUstate || !serializedState) return fail(m, "fmi2SerializeFMUstate", "null argument");
    if (size < sizeof magic + sizeof(State)) return fail(m, "fmi2SerializeFMUstate", "buffer too small");
    memcpy(serializedState, &magic, sizeof magic);
    memcpy(serializedState + sizeof magic, FMUstate, sizeof(State));
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate) {
    unsigned magic;
    CHECK_INSTANCE("fmi2DeSerializeFMUstate");
    if (!serializedState || !FMUstate) return fail(m, "fmi2DeSerializeFMUstate", "null argument");
    if (size != sizeof magic + sizeof(State)) return fail(m, "fmi2DeSerializeFMUstate", "wrong size");
    memcpy(&magic, serializedState, sizeof magic);
    if (magic != SERIAL_MAGIC) return fail(m, "fmi2DeSerializeFMUstate", "not a state of this FMU");
    if (!*FMUstate) {
        *FMUstate = malloc(sizeof(State));
        if (!*FMUstate) return fail(m, "fmi2DeSerializeFMUstate", "out of memory");
    }
    memcpy(*FMUstate, serializedState + sizeof magic, sizeof(State));
    return fmi2OK;
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
                                        const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[]) {
    (void)vUnknown_ref;
    (void)nUnknown;
    (void)vKnown_ref;
    (void)nKnown;
    (void)dvKnown;
    (void)dvUnknown;
    return unsupported(c, "fmi2GetDirectionalDerivative");
}

/* ---------------------------------------------------------------- Model Exchange */

#define CHECK_ME(func)                                                     \
    CHECK_INSTANCE(func);                                                  \
    if (m->type != fmi2ModelExchange) return fail(m, func, "only for Model Exchange")

fmi2Status fmi2EnterEventMode(fmi2Component c) {
    CHECK_ME("fmi2EnterEventMode");
    m->s.phase = PH_EVENT;
    return fmi2OK;
}

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *eventInfo) {
    CHECK_ME("fmi2NewDiscreteStates");
    if (!eventInfo) return fail(m, "fmi2NewDiscreteStates", "null argument");
    MODEL.update_memory(m->s.v, m->s.x, &m->s.mem);
    m->dirty = 1;
    eventInfo->newDiscreteStatesNeeded = fmi2False;
    eventInfo->terminateSimulation = fmi2False;
    eventInfo->nominalsOfContinuousStatesChanged = fmi2False;
    eventInfo->valuesOfContinuousStatesChanged = fmi2False;
    eventInfo->nextEventTimeDefined = fmi2False;
    eventInfo->nextEventTime = 0.0;
    return fmi2OK;
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) {
    CHECK_ME("fmi2EnterContinuousTimeMode");
    m->s.phase = PH_CONTINUOUS;
    return fmi2OK;
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi2Boolean *enterEventMode, fmi2Boolean *terminateSimulation) {
    CHECK_ME("fmi2CompletedIntegratorStep");
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!enterEventMode || !terminateSimulation) return fail(m, "fmi2CompletedIntegratorStep", "null argument");
    MODEL.update_memory(m->s.v, m->s.x, &m->s.mem);
    m->dirty = 1;
    *enterEventMode = fmi2False;
    *terminateSimulation = fmi2False;
    return fmi2OK;
}

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time) {
    CHECK_ME("fmi2SetTime");
    m->s.time = time;
    return fmi2OK;
}

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx) {
    CHECK_ME("fmi2SetContinuousStates");
    if (nx != (size_t)MODEL.n_states || (nx > 0 && !x)) return fail(m, "fmi2SetContinuousStates", "wrong number of states");
    if (nx > 0) memcpy(m->s.x, x, nx * sizeof(double));
    m->dirty = 1;
    return fmi2OK;
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real derivatives[], size_t nx) {
    CHECK_ME("fmi2GetDerivatives");
    if (nx != (size_t)MODEL.n_states || (nx > 0 && !derivatives)) return fail(m, "fmi2GetDerivatives", "wrong number of states");
    refresh(m);
    MODEL.derivatives(m->s.v, m->s.x, derivatives);
    return fmi2OK;
}

fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real eventIndicators[], size_t ni) {
    CHECK_ME("fmi2GetEventIndicators");
    (void)eventIndicators;
    return ni == 0 ? fmi2OK : fail(m, "fmi2GetEventIndicators", "this FMU has no event indicators");
}

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) {
    CHECK_ME("fmi2GetContinuousStates");
    if (nx != (size_t)MODEL.n_states || (nx > 0 && !x)) return fail(m, "fmi2GetContinuousStates", "wrong number of states");
    refresh(m);
    if (nx > 0) memcpy(x, m->s.x, nx * sizeof(double));
    return fmi2OK;
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x_nominal[], size_t nx) {
    size_t i;
    CHECK_ME("fmi2GetNominalsOfContinuousStates");
    if (nx != (size_t)MODEL.n_states || (nx > 0 && !x_nominal)) return fail(m, "fmi2GetNominalsOfContinuousStates", "wrong number of states");
    for (i = 0; i < nx; i++) x_nominal[i] = 1.0;
    return fmi2OK;
}

/* ---------------------------------------------------------------- Co-Simulation */

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    (void)vr;
    (void)nvr;
    (void)order;
    (void)value;
    return unsupported(c, "fmi2SetRealInputDerivatives");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[]) {
    (void)vr;
    (void)nvr;
    (void)order;
    (void)value;
    return unsupported(c, "fmi2GetRealOutputDerivatives");
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentCommunicationPoint) {
    double h = communicationStepSize, ss = 0.0;
    double n_sub;
    long i, n;
    CHECK_INSTANCE("fmi2DoStep");
    (void)noSetFMUStatePriorToCurrentCommunicationPoint;
    if (m->type != fmi2CoSimulation) return fail(m, "fmi2DoStep", "only for Co-Simulation");
    if (m->s.phase != PH_STEP) return fail(m, "fmi2DoStep", "not in step mode (call fmi2ExitInitializationMode first)");
    if (!(h >= 0.0) || !isfinite(h) || !isfinite(currentCommunicationPoint))
        return fail(m, "fmi2DoStep", "the communication step size must be finite and >= 0");
    if (MODEL.n_states > 0) {
        ss = m->s.v[m->solver_step_vr];
        n_sub = ceil(h / ss - 1e-9);
        if (n_sub > 1e9) return fail(m, "fmi2DoStep", "more than 1e9 solver steps in one communication step");
        n = h > 0.0 ? (long)(n_sub < 1.0 ? 1.0 : n_sub) : 0;
        for (i = 0; i + 1 < n; i++) rk4(m, ss);
        if (n > 0) rk4(m, h - (double)(n - 1) * ss);
    }
    m->s.time = currentCommunicationPoint + h;
    m->dirty = 1;
    if (!states_finite(m)) {
        m->s.phase = PH_ERROR;
        logmsg(m, fmi2Error, "logStatusError",
               "fmi2DoStep: the state became non-finite at t = %g; solver_step = %g is too large for the gains",
               m->s.time, ss);
        return fmi2Error;
    }
    MODEL.update_memory(m->s.v, m->s.x, &m->s.mem);
    return fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component c) {
    return unsupported(c, "fmi2CancelStep (fmi2DoStep never returns fmi2Pending)");
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    (void)s;
    (void)value;
    return unsupported(c, "fmi2GetStatus");
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    CHECK_INSTANCE("fmi2GetRealStatus");
    if (s != fmi2LastSuccessfulTime || !value) return unsupported(c, "fmi2GetRealStatus for this status kind");
    *value = m->s.time;
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    (void)s;
    (void)value;
    return unsupported(c, "fmi2GetIntegerStatus");
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    CHECK_INSTANCE("fmi2GetBooleanStatus");
    if (s != fmi2Terminated || !value) return unsupported(c, "fmi2GetBooleanStatus for this status kind");
    *value = fmi2False;
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    (void)s;
    (void)value;
    return unsupported(c, "fmi2GetStringStatus");
}
