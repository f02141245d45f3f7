/* The FMI 3.0 co-simulation interface of every native FMU: the variables of FMI 2.0
 * as arrays (value references per variable, see <prefix>_variables.h), the FMU layer
 * (ggfmu.h) and this library's model behind. No event mode, no clocks, no intermediate update:
 * those calls return an error and log why, and the model-exchange and
 * scheduled-execution instantiations return NULL; every function of
 * fmi3Functions.h is defined, as importers load them all. Nothing here computes. */
#include "fmi3Functions.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "ggfmu.h"

#define M (&ggfmu_this_model)

#define INSTANCE(c)                        \
    gg_instance *g = gg_instance_of(c);    \
    if (!g)                                \
        return fmi3Error

static void host_log(const gg_instance *g, gg_status status, const char *category,
                     const char *message)
{
    fmi3LogMessageCallback log = (fmi3LogMessageCallback)g->host.function;
    log(g->host.environment, (fmi3Status)status, category, message);
}

/* --------------------------------------------------------- version, logging */

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[])
{
    INSTANCE(instance);
    return (fmi3Status)gg_set_logging(g, "fmi3SetDebugLogging", loggingOn, nCategories,
                                      categories);
}

/* ------------------------------------------------------------------ lifecycle */

static void refuse(fmi3InstanceEnvironment env, fmi3LogMessageCallback log, const char *why)
{
    if (log)
        log(env, fmi3Error, "logStatusError", why);
}

/* Model exchange, scheduled execution: "MODEL: this FMU supports co-simulation only". */
static void co_simulation_only(fmi3InstanceEnvironment env, fmi3LogMessageCallback log)
{
    char why[128];
    snprintf(why, sizeof why, "%s: this FMU supports co-simulation only", M->identifier);
    refuse(env, log, why);
}

fmi3Instance fmi3InstantiateCoSimulation(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
    fmi3Boolean visible, fmi3Boolean loggingOn, fmi3Boolean eventModeUsed,
    fmi3Boolean earlyReturnAllowed, const fmi3ValueReference requiredIntermediateVariables[],
    size_t nRequiredIntermediateVariables, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage, fmi3IntermediateUpdateCallback intermediateUpdate)
{
    gg_host host;
    char problem[256] = "";
    (void)resourcePath; (void)visible; (void)earlyReturnAllowed;
    (void)requiredIntermediateVariables; (void)intermediateUpdate;
    if (!instanceName || !instanceName[0])
        snprintf(problem, sizeof problem, "%s: fmi3InstantiateCoSimulation: the instance name "
                 "is empty", M->identifier);
    else if (!instantiationToken || strcmp(instantiationToken, M->token) != 0)
        snprintf(problem, sizeof problem, "%s: fmi3InstantiateCoSimulation: the instantiation "
                 "token is not this FMU's (%s): another build of the model description?",
                 M->identifier, M->token);
    else if (eventModeUsed)
        snprintf(problem, sizeof problem, "%s: fmi3InstantiateCoSimulation: this FMU has no "
                 "event mode (hasEventMode=\"false\")", M->identifier);
    else if (nRequiredIntermediateVariables > 0)
        snprintf(problem, sizeof problem, "%s: fmi3InstantiateCoSimulation: this FMU provides "
                 "no intermediate update", M->identifier);
    if (problem[0]) {
        refuse(instanceEnvironment, logMessage, problem);
        return NULL;
    }
    host.alloc = calloc;
    host.release = free;
    host.log = logMessage ? host_log : NULL;
    host.host = NULL;
    host.function = (void (*)(void))logMessage;
    host.environment = instanceEnvironment;
    return gg_new(instanceName, &host, loggingOn);
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible,
                                          fmi3Boolean loggingOn,
                                          fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage)
{
    (void)instanceName; (void)instantiationToken; (void)resourcePath; (void)visible;
    (void)loggingOn;
    co_simulation_only(instanceEnvironment, logMessage);
    return NULL;
}

fmi3Instance fmi3InstantiateScheduledExecution(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
    fmi3Boolean visible, fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage, fmi3ClockUpdateCallback clockUpdate,
    fmi3LockPreemptionCallback lockPreemption, fmi3UnlockPreemptionCallback unlockPreemption)
{
    (void)instanceName; (void)instantiationToken; (void)resourcePath; (void)visible;
    (void)loggingOn; (void)clockUpdate; (void)lockPreemption; (void)unlockPreemption;
    co_simulation_only(instanceEnvironment, logMessage);
    return NULL;
}

void fmi3FreeInstance(fmi3Instance instance)
{
    gg_free(gg_instance_of(instance));
}

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined,
                                       fmi3Float64 tolerance, fmi3Float64 startTime,
                                       fmi3Boolean stopTimeDefined, fmi3Float64 stopTime)
{
    gg_status status;
    INSTANCE(instance);
    (void)toleranceDefined; (void)tolerance; (void)stopTimeDefined; (void)stopTime;
    status = gg_setup(g, "fmi3EnterInitializationMode", startTime);
    if (status != GG_OK)
        return (fmi3Status)status;
    return (fmi3Status)gg_enter_initialisation(g, "fmi3EnterInitializationMode");
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance)
{
    INSTANCE(instance);
    return (fmi3Status)gg_exit_initialisation(g, "fmi3ExitInitializationMode");
}

fmi3Status fmi3Terminate(fmi3Instance instance)
{
    INSTANCE(instance);
    return (fmi3Status)gg_terminate(g, "fmi3Terminate");
}

fmi3Status fmi3Reset(fmi3Instance instance)
{
    INSTANCE(instance);
    return (fmi3Status)gg_reset(g, "fmi3Reset");
}

/* -------------------------------------------------------------------- values */

fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, fmi3Float64 values[], size_t nValues)
{
    INSTANCE(instance);
    return (fmi3Status)gg_get_reals(g, "fmi3GetFloat64", 3, valueReferences, nValueReferences,
                                    values, nValues);
}

fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, const fmi3Float64 values[], size_t nValues)
{
    INSTANCE(instance);
    return (fmi3Status)gg_set_reals(g, "fmi3SetFloat64", 3, valueReferences, nValueReferences,
                                    values, nValues);
}

/* Types this FMU has no variables of. */
#define NO_SUCH_TYPE(fn, type, value_type, constness)                                      \
    fmi3Status fn(fmi3Instance instance, const fmi3ValueReference valueReferences[],       \
                  size_t nValueReferences, constness value_type values[], size_t nValues)  \
    {                                                                                      \
        INSTANCE(instance);                                                                \
        (void)valueReferences; (void)values; (void)nValues;                                \
        return (fmi3Status)gg_no_such_type(g, #fn, type, nValueReferences);                \
    }
#define NOTHING
NO_SUCH_TYPE(fmi3GetFloat32, "Float32", fmi3Float32, NOTHING)
NO_SUCH_TYPE(fmi3GetInt8, "Int8", fmi3Int8, NOTHING)
NO_SUCH_TYPE(fmi3GetUInt8, "UInt8", fmi3UInt8, NOTHING)
NO_SUCH_TYPE(fmi3GetInt16, "Int16", fmi3Int16, NOTHING)
NO_SUCH_TYPE(fmi3GetUInt16, "UInt16", fmi3UInt16, NOTHING)
NO_SUCH_TYPE(fmi3GetInt32, "Int32", fmi3Int32, NOTHING)
NO_SUCH_TYPE(fmi3GetUInt32, "UInt32", fmi3UInt32, NOTHING)
NO_SUCH_TYPE(fmi3GetUInt64, "UInt64", fmi3UInt64, NOTHING)
NO_SUCH_TYPE(fmi3SetFloat32, "Float32", fmi3Float32, const)
NO_SUCH_TYPE(fmi3SetInt8, "Int8", fmi3Int8, const)
NO_SUCH_TYPE(fmi3SetUInt8, "UInt8", fmi3UInt8, const)
NO_SUCH_TYPE(fmi3SetInt16, "Int16", fmi3Int16, const)
NO_SUCH_TYPE(fmi3SetUInt16, "UInt16", fmi3UInt16, const)
NO_SUCH_TYPE(fmi3SetInt32, "Int32", fmi3Int32, const)
NO_SUCH_TYPE(fmi3SetUInt32, "UInt32", fmi3UInt32, const)
NO_SUCH_TYPE(fmi3SetUInt64, "UInt64", fmi3UInt64, const)

/* The Boolean inputs, if the model has any: fmi3Boolean is a bool, passed through ints,
 * one value per reference (they are scalars). */
#define MAX_BOOLEANS 256

static int boolean_counts(gg_instance *g, const char *fn, size_t nvr, size_t nvalues)
{
    if (nvr != nvalues) {
        gg_log(g, GG_ERROR, "%s: the value references hold %lu values, %lu given", fn,
               (unsigned long)nvr, (unsigned long)nvalues);
        return 0;
    }
    if (nvr > MAX_BOOLEANS) {
        gg_log(g, GG_ERROR, "%s: more than %d value references in one call", fn, MAX_BOOLEANS);
        return 0;
    }
    return 1;
}

fmi3Status fmi3GetBoolean(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, fmi3Boolean values[], size_t nValues)
{
    int v[MAX_BOOLEANS];
    size_t i;
    gg_status st;
    INSTANCE(instance);
    if (M->nbooleans == 0)
        return (fmi3Status)gg_no_such_type(g, "fmi3GetBoolean", "Boolean", nValueReferences);
    if (!boolean_counts(g, "fmi3GetBoolean", nValueReferences, nValues))
        return fmi3Error;
    st = gg_get_booleans(g, "fmi3GetBoolean", 3, valueReferences, nValueReferences,
                         nValueReferences && values ? v : NULL);
    for (i = 0; st == GG_OK && i < nValueReferences; i++)
        values[i] = v[i] != 0;
    return (fmi3Status)st;
}

fmi3Status fmi3SetBoolean(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, const fmi3Boolean values[], size_t nValues)
{
    int v[MAX_BOOLEANS];
    size_t i;
    INSTANCE(instance);
    if (M->nbooleans == 0)
        return (fmi3Status)gg_no_such_type(g, "fmi3SetBoolean", "Boolean", nValueReferences);
    if (!boolean_counts(g, "fmi3SetBoolean", nValueReferences, nValues))
        return fmi3Error;
    for (i = 0; values && i < nValueReferences; i++)
        v[i] = values[i] ? 1 : 0;
    return (fmi3Status)gg_set_booleans(g, "fmi3SetBoolean", 3, valueReferences, nValueReferences,
                                       nValueReferences && values ? v : NULL);
}

/* The Int64 and String variables, if the model has any (its own callbacks). */
fmi3Status fmi3GetInt64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                        size_t nValueReferences, fmi3Int64 values[], size_t nValues)
{
    INSTANCE(instance);
    if (!M->get_integers)
        return (fmi3Status)gg_no_such_type(g, "fmi3GetInt64", "Int64", nValueReferences);
    return (fmi3Status)M->get_integers(g, "fmi3GetInt64", 3, valueReferences, nValueReferences,
                                       values, nValues);
}

fmi3Status fmi3SetInt64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                        size_t nValueReferences, const fmi3Int64 values[], size_t nValues)
{
    INSTANCE(instance);
    if (!M->set_integers)
        return (fmi3Status)gg_no_such_type(g, "fmi3SetInt64", "Int64", nValueReferences);
    return (fmi3Status)M->set_integers(g, "fmi3SetInt64", 3, valueReferences, nValueReferences,
                                       values, nValues);
}

fmi3Status fmi3GetString(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                         size_t nValueReferences, fmi3String values[], size_t nValues)
{
    INSTANCE(instance);
    if (!M->get_strings)
        return (fmi3Status)gg_no_such_type(g, "fmi3GetString", "String", nValueReferences);
    return (fmi3Status)M->get_strings(g, "fmi3GetString", 3, valueReferences, nValueReferences,
                                      values, nValues);
}

fmi3Status fmi3SetString(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                         size_t nValueReferences, const fmi3String values[], size_t nValues)
{
    INSTANCE(instance);
    if (!M->set_strings)
        return (fmi3Status)gg_no_such_type(g, "fmi3SetString", "String", nValueReferences);
    return (fmi3Status)M->set_strings(g, "fmi3SetString", 3, valueReferences, nValueReferences,
                                      values, nValues);
}

fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                         size_t nValueReferences, size_t valueSizes[], fmi3Binary values[],
                         size_t nValues)
{
    INSTANCE(instance);
    (void)valueReferences; (void)valueSizes; (void)values; (void)nValues;
    return (fmi3Status)gg_no_such_type(g, "fmi3GetBinary", "Binary", nValueReferences);
}

fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                         size_t nValueReferences, const size_t valueSizes[],
                         const fmi3Binary values[], size_t nValues)
{
    INSTANCE(instance);
    (void)valueReferences; (void)valueSizes; (void)values; (void)nValues;
    return (fmi3Status)gg_no_such_type(g, "fmi3SetBinary", "Binary", nValueReferences);
}

fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                        size_t nValueReferences, fmi3Clock values[])
{
    INSTANCE(instance);
    (void)valueReferences; (void)values;
    return (fmi3Status)gg_no_such_type(g, "fmi3GetClock", "Clock", nValueReferences);
}

fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                        size_t nValueReferences, const fmi3Clock values[])
{
    INSTANCE(instance);
    (void)valueReferences; (void)values;
    return (fmi3Status)gg_no_such_type(g, "fmi3SetClock", "Clock", nValueReferences);
}

/* ----------------------------------------------------------------- FMU state */

fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *FMUState)
{
    INSTANCE(instance);
    return (fmi3Status)gg_get_state(g, "fmi3GetFMUState", (gg_snapshot **)FMUState);
}

fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState FMUState)
{
    INSTANCE(instance);
    return (fmi3Status)gg_set_state(g, "fmi3SetFMUState", FMUState);
}

fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *FMUState)
{
    INSTANCE(instance);
    return (fmi3Status)gg_free_state(g, "fmi3FreeFMUState", (gg_snapshot **)FMUState);
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState FMUState,
                                      size_t *size)
{
    INSTANCE(instance);
    return (fmi3Status)gg_serialized_size(g, "fmi3SerializedFMUStateSize", FMUState, size);
}

fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState FMUState,
                                 fmi3Byte serializedState[], size_t size)
{
    INSTANCE(instance);
    return (fmi3Status)gg_serialize(g, "fmi3SerializeFMUState", FMUState, serializedState,
                                    size);
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[],
                                   size_t size, fmi3FMUState *FMUState)
{
    INSTANCE(instance);
    return (fmi3Status)gg_deserialize(g, "fmi3DeserializeFMUState", serializedState, size,
                                      (gg_snapshot **)FMUState);
}

/* ------------------------------------------------------------ co-simulation */

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint,
                      fmi3Float64 communicationStepSize,
                      fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation,
                      fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime)
{
    gg_status status;
    INSTANCE(instance);
    (void)noSetFMUStatePriorToCurrentPoint;
    status = gg_do_step(g, "fmi3DoStep", currentCommunicationPoint, communicationStepSize);
    if (eventHandlingNeeded)
        *eventHandlingNeeded = fmi3False;
    if (terminateSimulation)
        *terminateSimulation = fmi3False;
    if (earlyReturn)
        *earlyReturn = fmi3False;
    if (lastSuccessfulTime)
        *lastSuccessfulTime = gg_time(g);
    return (fmi3Status)status;
}

/* ------------------------------------------------- what this FMU does not have */

#define UNSUPPORTED(fn, why)                                                               \
    INSTANCE(instance);                                                                    \
    return (fmi3Status)gg_unsupported(g, fn, why)
#define NO_EVENT_MODE "this FMU has no event mode"
#define NO_CLOCKS "this FMU has no clocks"

fmi3Status fmi3EnterEventMode(fmi3Instance instance)
{
    UNSUPPORTED("fmi3EnterEventMode", NO_EVENT_MODE);
}

fmi3Status fmi3EnterStepMode(fmi3Instance instance)
{
    UNSUPPORTED("fmi3EnterStepMode", NO_EVENT_MODE);
}

fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance instance)
{
    UNSUPPORTED("fmi3EvaluateDiscreteStates", NO_EVENT_MODE);
}

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *discreteStatesNeedUpdate,
                                    fmi3Boolean *terminateSimulation,
                                    fmi3Boolean *nominalsOfContinuousStatesChanged,
                                    fmi3Boolean *valuesOfContinuousStatesChanged,
                                    fmi3Boolean *nextEventTimeDefined,
                                    fmi3Float64 *nextEventTime)
{
    (void)discreteStatesNeedUpdate; (void)terminateSimulation;
    (void)nominalsOfContinuousStatesChanged; (void)valuesOfContinuousStatesChanged;
    (void)nextEventTimeDefined; (void)nextEventTime;
    UNSUPPORTED("fmi3UpdateDiscreteStates", NO_EVENT_MODE);
}

fmi3Status fmi3EnterConfigurationMode(fmi3Instance instance)
{
    UNSUPPORTED("fmi3EnterConfigurationMode", "this FMU has no structural parameters");
}

fmi3Status fmi3ExitConfigurationMode(fmi3Instance instance)
{
    UNSUPPORTED("fmi3ExitConfigurationMode", "this FMU has no structural parameters");
}

fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance instance,
                                               fmi3ValueReference valueReference,
                                               size_t *nDependencies)
{
    (void)valueReference; (void)nDependencies;
    UNSUPPORTED("fmi3GetNumberOfVariableDependencies", "see the model description");
}

fmi3Status fmi3GetVariableDependencies(fmi3Instance instance, fmi3ValueReference dependent,
                                       size_t elementIndicesOfDependent[],
                                       fmi3ValueReference independents[],
                                       size_t elementIndicesOfIndependents[],
                                       fmi3DependencyKind dependencyKinds[],
                                       size_t nDependencies)
{
    (void)dependent; (void)elementIndicesOfDependent; (void)independents;
    (void)elementIndicesOfIndependents; (void)dependencyKinds; (void)nDependencies;
    UNSUPPORTED("fmi3GetVariableDependencies", "see the model description");
}

fmi3Status fmi3GetDirectionalDerivative(fmi3Instance instance,
                                        const fmi3ValueReference unknowns[], size_t nUnknowns,
                                        const fmi3ValueReference knowns[], size_t nKnowns,
                                        const fmi3Float64 seed[], size_t nSeed,
                                        fmi3Float64 sensitivity[], size_t nSensitivity)
{
    (void)unknowns; (void)nUnknowns; (void)knowns; (void)nKnowns; (void)seed; (void)nSeed;
    (void)sensitivity; (void)nSensitivity;
    UNSUPPORTED("fmi3GetDirectionalDerivative", "derivatives are not provided");
}

fmi3Status fmi3GetAdjointDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[],
                                    size_t nUnknowns, const fmi3ValueReference knowns[],
                                    size_t nKnowns, const fmi3Float64 seed[], size_t nSeed,
                                    fmi3Float64 sensitivity[], size_t nSensitivity)
{
    (void)unknowns; (void)nUnknowns; (void)knowns; (void)nKnowns; (void)seed; (void)nSeed;
    (void)sensitivity; (void)nSensitivity;
    UNSUPPORTED("fmi3GetAdjointDerivative", "derivatives are not provided");
}

fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance,
                                    const fmi3ValueReference valueReferences[],
                                    size_t nValueReferences, const fmi3Int32 orders[],
                                    fmi3Float64 values[], size_t nValues)
{
    (void)valueReferences; (void)nValueReferences; (void)orders; (void)values; (void)nValues;
    UNSUPPORTED("fmi3GetOutputDerivatives", "output derivatives are not provided");
}

fmi3Status fmi3GetIntervalDecimal(fmi3Instance instance,
                                  const fmi3ValueReference valueReferences[],
                                  size_t nValueReferences, fmi3Float64 intervals[],
                                  fmi3IntervalQualifier qualifiers[])
{
    (void)valueReferences; (void)nValueReferences; (void)intervals; (void)qualifiers;
    UNSUPPORTED("fmi3GetIntervalDecimal", NO_CLOCKS);
}

fmi3Status fmi3GetIntervalFraction(fmi3Instance instance,
                                   const fmi3ValueReference valueReferences[],
                                   size_t nValueReferences, fmi3UInt64 counters[],
                                   fmi3UInt64 resolutions[], fmi3IntervalQualifier qualifiers[])
{
    (void)valueReferences; (void)nValueReferences; (void)counters; (void)resolutions;
    (void)qualifiers;
    UNSUPPORTED("fmi3GetIntervalFraction", NO_CLOCKS);
}

fmi3Status fmi3GetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                               size_t nValueReferences, fmi3Float64 shifts[])
{
    (void)valueReferences; (void)nValueReferences; (void)shifts;
    UNSUPPORTED("fmi3GetShiftDecimal", NO_CLOCKS);
}

fmi3Status fmi3GetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, fmi3UInt64 counters[],
                                fmi3UInt64 resolutions[])
{
    (void)valueReferences; (void)nValueReferences; (void)counters; (void)resolutions;
    UNSUPPORTED("fmi3GetShiftFraction", NO_CLOCKS);
}

fmi3Status fmi3SetIntervalDecimal(fmi3Instance instance,
                                  const fmi3ValueReference valueReferences[],
                                  size_t nValueReferences, const fmi3Float64 intervals[])
{
    (void)valueReferences; (void)nValueReferences; (void)intervals;
    UNSUPPORTED("fmi3SetIntervalDecimal", NO_CLOCKS);
}

fmi3Status fmi3SetIntervalFraction(fmi3Instance instance,
                                   const fmi3ValueReference valueReferences[],
                                   size_t nValueReferences, const fmi3UInt64 counters[],
                                   const fmi3UInt64 resolutions[])
{
    (void)valueReferences; (void)nValueReferences; (void)counters; (void)resolutions;
    UNSUPPORTED("fmi3SetIntervalFraction", NO_CLOCKS);
}

fmi3Status fmi3SetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                               size_t nValueReferences, const fmi3Float64 shifts[])
{
    (void)valueReferences; (void)nValueReferences; (void)shifts;
    UNSUPPORTED("fmi3SetShiftDecimal", NO_CLOCKS);
}

fmi3Status fmi3SetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, const fmi3UInt64 counters[],
                                const fmi3UInt64 resolutions[])
{
    (void)valueReferences; (void)nValueReferences; (void)counters; (void)resolutions;
    UNSUPPORTED("fmi3SetShiftFraction", NO_CLOCKS);
}

/* Model exchange and scheduled execution: instantiation already refuses them. */

fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance)
{
    UNSUPPORTED("fmi3EnterContinuousTimeMode", "this FMU supports co-simulation only");
}

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance,
                                       fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi3Boolean *enterEventMode,
                                       fmi3Boolean *terminateSimulation)
{
    (void)noSetFMUStatePriorToCurrentPoint; (void)enterEventMode; (void)terminateSimulation;
    UNSUPPORTED("fmi3CompletedIntegratorStep", "this FMU supports co-simulation only");
}

fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time)
{
    (void)time;
    UNSUPPORTED("fmi3SetTime", "this FMU supports co-simulation only");
}

#define NO_STATES(fn, constness)                                                           \
    fmi3Status fn(fmi3Instance instance, constness fmi3Float64 values[], size_t n)         \
    {                                                                                      \
        (void)values; (void)n;                                                             \
        UNSUPPORTED(#fn, "this FMU supports co-simulation only");                          \
    }
NO_STATES(fmi3SetContinuousStates, const)
NO_STATES(fmi3GetContinuousStateDerivatives, NOTHING)
NO_STATES(fmi3GetEventIndicators, NOTHING)
NO_STATES(fmi3GetContinuousStates, NOTHING)
NO_STATES(fmi3GetNominalsOfContinuousStates, NOTHING)

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *nEventIndicators)
{
    (void)nEventIndicators;
    UNSUPPORTED("fmi3GetNumberOfEventIndicators", "this FMU supports co-simulation only");
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *nContinuousStates)
{
    (void)nContinuousStates;
    UNSUPPORTED("fmi3GetNumberOfContinuousStates", "this FMU supports co-simulation only");
}

fmi3Status fmi3ActivateModelPartition(fmi3Instance instance, fmi3ValueReference clockReference,
                                      fmi3Float64 activationTime)
{
    (void)clockReference; (void)activationTime;
    UNSUPPORTED("fmi3ActivateModelPartition", "this FMU supports co-simulation only");
}
