/* The FMI 2.0 co-simulation interface of every native FMU: FMI types and names in,
 * the FMU layer (ggfmu.h) and this library's model behind. Nothing here computes. */
#include "fmi2Functions.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "ggfmu.h"

#define M (&ggfmu_this_model)

/* Every function starts by finding its live instance; a bad handle is an error. */
#define INSTANCE(c)                        \
    gg_instance *g = gg_instance_of(c);    \
    if (!g)                                \
        return fmi2Error

/* The host logger takes a printf format: hand it the message with '%' escaped. */
static void host_log(const gg_instance *g, gg_status status, const char *category,
                 const char *message)
{
    const fmi2CallbackFunctions *cb = g->host.host;
    char escaped[2048];
    size_t i, j = 0;
    for (i = 0; message[i] && j + 2 < sizeof escaped; i++) {
        if (message[i] == '%')
            escaped[j++] = '%';
        escaped[j++] = message[i];
    }
    escaped[j] = '\0';
    cb->logger(g->host.environment, g->name, (fmi2Status)status, category, escaped);
}

/* --------------------------------------------------------- version, logging */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[])
{
    INSTANCE(c);
    return (fmi2Status)gg_set_logging(g, "fmi2SetDebugLogging", loggingOn, nCategories,
                                      categories);
}

/* ------------------------------------------------------------------ lifecycle */

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                              fmi2Boolean loggingOn)
{
    gg_host host;
    const char *name = instanceName ? instanceName : "";
    char problem[256] = "";
    (void)fmuResourceLocation;   /* no model needs resources */
    (void)visible;
    if (!functions)
        return NULL;
    host.alloc = functions->allocateMemory ? functions->allocateMemory : calloc;
    host.release = functions->freeMemory ? functions->freeMemory : free;
    host.log = functions->logger ? host_log : NULL;
    host.host = functions;
    host.function = NULL;
    host.environment = functions->componentEnvironment;
    if (!instanceName || !instanceName[0])
        snprintf(problem, sizeof problem, "the instance name is empty");
    else if (fmuType != fmi2CoSimulation)
        snprintf(problem, sizeof problem, "this FMU supports co-simulation only");
    else if (!fmuGUID || strcmp(fmuGUID, M->token) != 0)
        snprintf(problem, sizeof problem, "the GUID is not this FMU's (%s): another build of "
                 "the model description?", M->token);
    if (problem[0]) {
        if (functions->logger)
            functions->logger(functions->componentEnvironment, name, fmi2Error,
                              "logStatusError", "%s: fmi2Instantiate: %s", M->identifier,
                              problem);
        return NULL;
    }
    return gg_new(name, &host, loggingOn);
}

void fmi2FreeInstance(fmi2Component c)
{
    gg_free(gg_instance_of(c));
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined,
                               fmi2Real tolerance, fmi2Real startTime,
                               fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    INSTANCE(c);
    (void)toleranceDefined; (void)tolerance; (void)stopTimeDefined; (void)stopTime;
    return (fmi2Status)gg_setup(g, "fmi2SetupExperiment", startTime);
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    INSTANCE(c);
    return (fmi2Status)gg_enter_initialisation(g, "fmi2EnterInitializationMode");
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    INSTANCE(c);
    return (fmi2Status)gg_exit_initialisation(g, "fmi2ExitInitializationMode");
}

fmi2Status fmi2Terminate(fmi2Component c)
{
    INSTANCE(c);
    return (fmi2Status)gg_terminate(g, "fmi2Terminate");
}

fmi2Status fmi2Reset(fmi2Component c)
{
    INSTANCE(c);
    return (fmi2Status)gg_reset(g, "fmi2Reset");
}

/* -------------------------------------------------------------------- values */

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       fmi2Real value[])
{
    INSTANCE(c);
    return (fmi2Status)gg_get_reals(g, "fmi2GetReal", 2, vr, nvr, value, nvr);
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       const fmi2Real value[])
{
    INSTANCE(c);
    return (fmi2Status)gg_set_reals(g, "fmi2SetReal", 2, vr, nvr, value, nvr);
}

/* The Boolean inputs (fmi2Boolean is an int), if the model has any. */
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Boolean value[])
{
    INSTANCE(c);
    if (M->nbooleans == 0)
        return (fmi2Status)gg_no_such_type(g, "fmi2GetBoolean", "Boolean", nvr);
    return (fmi2Status)gg_get_booleans(g, "fmi2GetBoolean", 2, vr, nvr, value);
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Boolean value[])
{
    INSTANCE(c);
    if (M->nbooleans == 0)
        return (fmi2Status)gg_no_such_type(g, "fmi2SetBoolean", "Boolean", nvr);
    return (fmi2Status)gg_set_booleans(g, "fmi2SetBoolean", 2, vr, nvr, value);
}

/* The Integer and String variables, if the model has any (its own callbacks). */
fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Integer value[])
{
    INSTANCE(c);
    if (!M->get_integers)
        return (fmi2Status)gg_no_such_type(g, "fmi2GetInteger", "Integer", nvr);
    return (fmi2Status)M->get_integers(g, "fmi2GetInteger", 2, vr, nvr, value, nvr);
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Integer value[])
{
    INSTANCE(c);
    if (!M->set_integers)
        return (fmi2Status)gg_no_such_type(g, "fmi2SetInteger", "Integer", nvr);
    return (fmi2Status)M->set_integers(g, "fmi2SetInteger", 2, vr, nvr, value, nvr);
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         fmi2String value[])
{
    INSTANCE(c);
    if (!M->get_strings)
        return (fmi2Status)gg_no_such_type(g, "fmi2GetString", "String", nvr);
    return (fmi2Status)M->get_strings(g, "fmi2GetString", 2, vr, nvr, value, nvr);
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         const fmi2String value[])
{
    INSTANCE(c);
    if (!M->set_strings)
        return (fmi2Status)gg_no_such_type(g, "fmi2SetString", "String", nvr);
    return (fmi2Status)M->set_strings(g, "fmi2SetString", 2, vr, nvr, value, nvr);
}

/* ----------------------------------------------------------------- FMU state */

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    INSTANCE(c);
    return (fmi2Status)gg_get_state(g, "fmi2GetFMUstate", (gg_snapshot **)FMUstate);
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate)
{
    INSTANCE(c);
    return (fmi2Status)gg_set_state(g, "fmi2SetFMUstate", FMUstate);
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    INSTANCE(c);
    return (fmi2Status)gg_free_state(g, "fmi2FreeFMUstate", (gg_snapshot **)FMUstate);
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size)
{
    INSTANCE(c);
    return (fmi2Status)gg_serialized_size(g, "fmi2SerializedFMUstateSize", FMUstate, size);
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate,
                                 fmi2Byte serializedState[], size_t size)
{
    INSTANCE(c);
    return (fmi2Status)gg_serialize(g, "fmi2SerializeFMUstate", FMUstate,
                                    (unsigned char *)serializedState, size);
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[],
                                   size_t size, fmi2FMUstate *FMUstate)
{
    INSTANCE(c);
    return (fmi2Status)gg_deserialize(g, "fmi2DeSerializeFMUstate",
                                      (const unsigned char *)serializedState, size,
                                      (gg_snapshot **)FMUstate);
}

/* ------------------------------------------------------------ co-simulation */

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                      fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    INSTANCE(c);
    (void)noSetFMUStatePriorToCurrentPoint;
    return (fmi2Status)gg_do_step(g, "fmi2DoStep", currentCommunicationPoint,
                                  communicationStepSize);
}

fmi2Status fmi2CancelStep(fmi2Component c)
{
    INSTANCE(c);
    return (fmi2Status)gg_unsupported(g, "fmi2CancelStep", "doStep never returns fmi2Pending");
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value)
{
    INSTANCE(c);
    if (s != fmi2LastSuccessfulTime || !value)
        return (fmi2Status)gg_unsupported(g, "fmi2GetRealStatus",
                                          "only fmi2LastSuccessfulTime is available");
    if (!gg_allowed(g, "fmi2GetRealStatus", GG_STEPPING | GG_TERMINATED))
        return fmi2Error;
    *value = gg_time(g);
    return fmi2OK;
}

#define NO_STATUS(fn, value_type)                                                          \
    fmi2Status fn(fmi2Component c, const fmi2StatusKind s, value_type *value)              \
    {                                                                                      \
        INSTANCE(c);                                                                       \
        (void)s; (void)value;                                                              \
        return (fmi2Status)gg_unsupported(g, #fn, "doStep never returns fmi2Pending");     \
    }
NO_STATUS(fmi2GetStatus, fmi2Status)
NO_STATUS(fmi2GetIntegerStatus, fmi2Integer)
NO_STATUS(fmi2GetBooleanStatus, fmi2Boolean)
NO_STATUS(fmi2GetStringStatus, fmi2String)

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                       size_t nvr, const fmi2Integer order[],
                                       const fmi2Real value[])
{
    INSTANCE(c);
    (void)vr; (void)nvr; (void)order; (void)value;
    gg_log(g, GG_ERROR, "fmi2SetRealInputDerivatives: the %s does not interpolate its inputs",
           M->what);
    return fmi2Error;
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                        size_t nvr, const fmi2Integer order[],
                                        fmi2Real value[])
{
    INSTANCE(c);
    (void)vr; (void)nvr; (void)order; (void)value;
    return (fmi2Status)gg_unsupported(g, "fmi2GetRealOutputDerivatives",
                                      "output derivatives are not provided");
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[],
                                        size_t nUnknown, const fmi2ValueReference vKnown_ref[],
                                        size_t nKnown, const fmi2Real dvKnown[],
                                        fmi2Real dvUnknown[])
{
    INSTANCE(c);
    (void)vUnknown_ref; (void)nUnknown; (void)vKnown_ref; (void)nKnown; (void)dvKnown;
    (void)dvUnknown;
    return (fmi2Status)gg_unsupported(g, "fmi2GetDirectionalDerivative",
                                      "directional derivatives are not provided");
}
