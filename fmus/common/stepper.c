/* One communication step of many FMI 2.0 Co-Simulation instances in one native call.
 *
 * For instance i = 0, 1, ..., n-1 in turn: fmi2SetReal(its 3 inputs), fmi2DoStep(t, h, fmi2True),
 * fmi2GetReal(its 5 outputs), through that instance's own function pointers, exactly the calls a
 * host makes one instance at a time. The loop stops at the first call that returns more than
 * fmi2Warning (as fmpy raises there): `failed` then holds the instance and `call` which of the
 * three calls (0 set, 1 step, 2 get); instances after it are not called. Returns the worst status
 * seen (fmi2OK when every call succeeded). */
#include <stddef.h>

#include "fmi2FunctionTypes.h"

#define N_IN 3
#define N_OUT 5

int hetcov_step_fmi2(size_t n, fmi2SetRealTYPE *const set_real[], fmi2DoStepTYPE *const do_step[],
                     fmi2GetRealTYPE *const get_real[], fmi2Component const component[],
                     const fmi2ValueReference vr_in[], const fmi2ValueReference vr_out[],
                     const fmi2Real inputs[], fmi2Real outputs[],
                     fmi2Real t, fmi2Real h, long *failed, int *call) {
    int worst = fmi2OK;
    size_t i;
    *failed = -1;
    *call = -1;
    for (i = 0; i < n; i++) {
        int s;
        s = set_real[i](component[i], vr_in + N_IN * i, N_IN, inputs + N_IN * i);
        if (s > worst) worst = s;
        if (s > fmi2Warning) { *failed = (long)i; *call = 0; return worst; }
        s = do_step[i](component[i], t, h, fmi2True);
        if (s > worst) worst = s;
        if (s > fmi2Warning) { *failed = (long)i; *call = 1; return worst; }
        s = get_real[i](component[i], vr_out + N_OUT * i, N_OUT, outputs + N_OUT * i);
        if (s > worst) worst = s;
        if (s > fmi2Warning) { *failed = (long)i; *call = 2; return worst; }
    }
    return worst;
}
