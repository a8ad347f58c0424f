// The FMI 3.0 co-simulation interface of a native FMU: the same instance, table and component as the
// FMI 2.0 interface of slave.hpp (one binary serves both; fmus/native_build.py packs it twice, with the
// model description of each version). Vectors stay scalars name[1]..name[n], as in FMI 2.0 (every FMI
// 3.0 importer reads them; OMSimulator's reads no arrays). Integer parameters are Int32, Boolean ones
// Boolean; the independent variable `time` has the value reference after the table's.
#pragma once

#include "fmi3Functions.h"

namespace cosim::fmu
{
  inline Instance * of3(fmi3Instance c) { return static_cast<Instance *>(c); }

  inline fmi3Status bad3(Instance & i, const char * call, fmi3ValueReference vr)
  {
    i.log(fmi2Error, i.name + ": " + call + " of value reference " + std::to_string(vr));
    return fmi3Error;
  }

  /// The FMI 3.0 calls this FMU does not have (model exchange, scheduled execution, clocks, states,
  /// derivatives, configuration mode): fmi3Error with a message.
  inline fmi3Status unsupported(fmi3Instance c, const char * call)
  {
    if (c)
      of3(c)->log(fmi2Error, of3(c)->name + ": " + call + " is not supported by " + MODEL_IDENTIFIER);
    return fmi3Error;
  }
} // namespace cosim::fmu

extern "C" {

const char * fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance, fmi3Boolean, size_t, const fmi3String[]) { return fmi3OK; }

fmi3Instance fmi3InstantiateCoSimulation(
  fmi3String name, fmi3String token, fmi3String resources, fmi3Boolean visible, fmi3Boolean logging,
  fmi3Boolean eventModeUsed, fmi3Boolean earlyReturnAllowed, const fmi3ValueReference[], size_t,
  fmi3InstanceEnvironment env, fmi3LogMessageCallback logMessage, fmi3IntermediateUpdateCallback)
{
  (void)visible, (void)logging, (void)earlyReturnAllowed;
  auto i = std::make_unique<Instance>();
  i->name = name ? name : "";
  i->env3 = env;
  i->log3 = reinterpret_cast<void (*)(void *, int, const char *, const char *)>(logMessage);
  if (eventModeUsed)
  {
    i->log(fmi2Error, i->name + ": " + MODEL_IDENTIFIER + " has no event mode");
    return nullptr;
  }
  if (!token || std::strcmp(token, INSTANTIATION_TOKEN) != 0)
  {
    i->log(fmi2Error, i->name + ": the instantiation token does not match this binary's (" + INSTANTIATION_TOKEN + ")");
    return nullptr;
  }
  i->resources = resources ? resources : "";
  set_starts(*i);
  return i.release();
}

fmi3Instance fmi3InstantiateModelExchange(
  fmi3String, fmi3String, fmi3String, fmi3Boolean, fmi3Boolean, fmi3InstanceEnvironment, fmi3LogMessageCallback)
{
  return nullptr; // co-simulation only (the model description declares no ModelExchange)
}

fmi3Instance fmi3InstantiateScheduledExecution(
  fmi3String, fmi3String, fmi3String, fmi3Boolean, fmi3Boolean, fmi3InstanceEnvironment, fmi3LogMessageCallback,
  fmi3ClockUpdateCallback, fmi3LockPreemptionCallback, fmi3UnlockPreemptionCallback)
{
  return nullptr;
}

void fmi3FreeInstance(fmi3Instance c) { delete of3(c); }

fmi3Status fmi3EnterInitializationMode(
  fmi3Instance c, fmi3Boolean tolDef, fmi3Float64 tol, fmi3Float64 start, fmi3Boolean stopDef, fmi3Float64 stop)
{
  (void)tolDef, (void)tol, (void)stopDef, (void)stop;
  Instance & i = *of3(c);
  i.t0 = i.time = start;
  i.params_dirty = true, i.in_init = true;
  return fmi3OK;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance c) { return exit_initialization(*of3(c)) ? fmi3OK : fmi3Error; }
fmi3Status fmi3EnterEventMode(fmi3Instance c) { return unsupported(c, "fmi3EnterEventMode"); }
fmi3Status fmi3Terminate(fmi3Instance) { return fmi3OK; }

fmi3Status fmi3Reset(fmi3Instance c)
{
  reset(*of3(c));
  return fmi3OK;
}

fmi3Status fmi3GetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3Float64 value[], size_t nv)
{
  Instance & i = *of3(c);
  if (nv != n)
    return bad3(i, "fmi3GetFloat64 (one value per scalar)", n ? vr[0] : 0);
  if (i.in_init)
    refresh(i);
  for (size_t k = 0; k < n; ++k)
  {
    if (vr[k] == N_VARIABLES) // time
    {
      value[k] = i.time;
      continue;
    }
    if (!valid_vr(vr[k]) || VARIABLES[vr[k]].type != REAL)
      return bad3(i, "fmi3GetFloat64", vr[k]);
    const Var & v = VARIABLES[vr[k]];
    value[k] = v.causality == PARAMETER ? i.reals[v.slot] : v.causality == INPUT ? i.u[v.slot] : i.y[v.slot];
  }
  return fmi3OK;
}

fmi3Status fmi3SetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3Float64 value[], size_t nv)
{
  Instance & i = *of3(c);
  if (nv != n)
    return bad3(i, "fmi3SetFloat64 (one value per scalar)", n ? vr[0] : 0);
  for (size_t k = 0; k < n; ++k)
  {
    if (!valid_vr(vr[k]) || VARIABLES[vr[k]].type != REAL || VARIABLES[vr[k]].causality == OUTPUT)
      return bad3(i, "fmi3SetFloat64", vr[k]);
    const Var & v = VARIABLES[vr[k]];
    if (v.causality == PARAMETER)
      i.reals[v.slot] = value[k], i.params_dirty = true;
    else
      i.u[v.slot] = value[k], i.inputs_dirty = true;
  }
  return fmi3OK;
}

fmi3Status fmi3GetInt32(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3Int32 value[], size_t nv)
{
  Instance & i = *of3(c);
  for (size_t k = 0; k < n && nv == n; ++k)
  {
    if (!valid_vr(vr[k]) || VARIABLES[vr[k]].type != INTEGER)
      return bad3(i, "fmi3GetInt32", vr[k]);
    value[k] = i.ints[VARIABLES[vr[k]].slot];
  }
  return nv == n ? fmi3OK : bad3(i, "fmi3GetInt32 (one value per scalar)", n ? vr[0] : 0);
}

fmi3Status fmi3SetInt32(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3Int32 value[], size_t nv)
{
  Instance & i = *of3(c);
  for (size_t k = 0; k < n && nv == n; ++k)
  {
    if (!valid_vr(vr[k]) || VARIABLES[vr[k]].type != INTEGER)
      return bad3(i, "fmi3SetInt32", vr[k]);
    i.ints[VARIABLES[vr[k]].slot] = value[k], i.params_dirty = true;
  }
  return nv == n ? fmi3OK : bad3(i, "fmi3SetInt32 (one value per scalar)", n ? vr[0] : 0);
}

fmi3Status fmi3GetBoolean(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3Boolean value[], size_t nv)
{
  Instance & i = *of3(c);
  for (size_t k = 0; k < n && nv == n; ++k)
  {
    if (!valid_vr(vr[k]) || VARIABLES[vr[k]].type != BOOLEAN)
      return bad3(i, "fmi3GetBoolean", vr[k]);
    value[k] = i.ints[VARIABLES[vr[k]].slot] != 0;
  }
  return nv == n ? fmi3OK : bad3(i, "fmi3GetBoolean (one value per scalar)", n ? vr[0] : 0);
}

fmi3Status fmi3SetBoolean(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3Boolean value[], size_t nv)
{
  Instance & i = *of3(c);
  for (size_t k = 0; k < n && nv == n; ++k)
  {
    if (!valid_vr(vr[k]) || VARIABLES[vr[k]].type != BOOLEAN)
      return bad3(i, "fmi3SetBoolean", vr[k]);
    i.ints[VARIABLES[vr[k]].slot] = value[k] ? 1 : 0, i.params_dirty = true;
  }
  return nv == n ? fmi3OK : bad3(i, "fmi3SetBoolean (one value per scalar)", n ? vr[0] : 0);
}

fmi3Status fmi3GetString(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3String value[], size_t nv)
{
  Instance & i = *of3(c);
  for (size_t k = 0; k < n && nv == n; ++k)
  {
    if (!valid_vr(vr[k]) || VARIABLES[vr[k]].type != STRING)
      return bad3(i, "fmi3GetString", vr[k]);
    value[k] = i.strings[VARIABLES[vr[k]].slot].c_str();
  }
  return nv == n ? fmi3OK : bad3(i, "fmi3GetString (one value per scalar)", n ? vr[0] : 0);
}

fmi3Status fmi3SetString(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3String value[], size_t nv)
{
  Instance & i = *of3(c);
  for (size_t k = 0; k < n && nv == n; ++k)
  {
    if (!valid_vr(vr[k]) || VARIABLES[vr[k]].type != STRING || !value[k])
      return bad3(i, "fmi3SetString", vr[k]);
    i.strings[VARIABLES[vr[k]].slot] = value[k], i.params_dirty = true;
  }
  return nv == n ? fmi3OK : bad3(i, "fmi3SetString (one value per scalar)", n ? vr[0] : 0);
}

fmi3Status fmi3EnterStepMode(fmi3Instance) { return fmi3OK; }

fmi3Status fmi3DoStep(
  fmi3Instance c, fmi3Float64 t, fmi3Float64 h, fmi3Boolean, fmi3Boolean * eventHandlingNeeded,
  fmi3Boolean * terminateSimulation, fmi3Boolean * earlyReturn, fmi3Float64 * lastSuccessfulTime)
{
  Instance & i = *of3(c);
  const bool ok = do_step(i, t, h);
  if (eventHandlingNeeded)
    *eventHandlingNeeded = false;
  if (terminateSimulation)
    *terminateSimulation = false;
  if (earlyReturn)
    *earlyReturn = false;
  if (lastSuccessfulTime)
    *lastSuccessfulTime = i.time;
  return ok ? fmi3OK : fmi3Error;
}

// the variable types this FMU has none of, and the calls of interfaces it does not implement
#define COSIM_NO_TYPE(T, V)                                                                                      \
  fmi3Status fmi3Get##T(fmi3Instance c, const fmi3ValueReference[], size_t n, V[], size_t)                     \
  {                                                                                                            \
    return n ? unsupported(c, "fmi3Get" #T) : fmi3OK;                                                          \
  }                                                                                                            \
  fmi3Status fmi3Set##T(fmi3Instance c, const fmi3ValueReference[], size_t n, const V[], size_t)               \
  {                                                                                                            \
    return n ? unsupported(c, "fmi3Set" #T) : fmi3OK;                                                          \
  }
COSIM_NO_TYPE(Float32, fmi3Float32)
COSIM_NO_TYPE(Int8, fmi3Int8)
COSIM_NO_TYPE(UInt8, fmi3UInt8)
COSIM_NO_TYPE(Int16, fmi3Int16)
COSIM_NO_TYPE(UInt16, fmi3UInt16)
COSIM_NO_TYPE(UInt32, fmi3UInt32)
COSIM_NO_TYPE(Int64, fmi3Int64)
COSIM_NO_TYPE(UInt64, fmi3UInt64)
#undef COSIM_NO_TYPE

fmi3Status fmi3GetBinary(fmi3Instance c, const fmi3ValueReference[], size_t n, size_t[], fmi3Binary[], size_t)
{
  return n ? unsupported(c, "fmi3GetBinary") : fmi3OK;
}
fmi3Status fmi3SetBinary(fmi3Instance c, const fmi3ValueReference[], size_t n, const size_t[], const fmi3Binary[], size_t)
{
  return n ? unsupported(c, "fmi3SetBinary") : fmi3OK;
}
fmi3Status fmi3GetClock(fmi3Instance c, const fmi3ValueReference[], size_t n, fmi3Clock[])
{
  return n ? unsupported(c, "fmi3GetClock") : fmi3OK;
}
fmi3Status fmi3SetClock(fmi3Instance c, const fmi3ValueReference[], size_t n, const fmi3Clock[])
{
  return n ? unsupported(c, "fmi3SetClock") : fmi3OK;
}
fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance c, fmi3ValueReference, size_t *)
{
  return unsupported(c, "fmi3GetNumberOfVariableDependencies");
}
fmi3Status fmi3GetVariableDependencies(
  fmi3Instance c, fmi3ValueReference, size_t[], fmi3ValueReference[], size_t[], fmi3DependencyKind[], size_t)
{
  return unsupported(c, "fmi3GetVariableDependencies");
}
fmi3Status fmi3GetFMUState(fmi3Instance c, fmi3FMUState *) { return unsupported(c, "fmi3GetFMUState"); }
fmi3Status fmi3SetFMUState(fmi3Instance c, fmi3FMUState) { return unsupported(c, "fmi3SetFMUState"); }
fmi3Status fmi3FreeFMUState(fmi3Instance c, fmi3FMUState *) { return unsupported(c, "fmi3FreeFMUState"); }
fmi3Status fmi3SerializedFMUStateSize(fmi3Instance c, fmi3FMUState, size_t *)
{
  return unsupported(c, "fmi3SerializedFMUStateSize");
}
fmi3Status fmi3SerializeFMUState(fmi3Instance c, fmi3FMUState, fmi3Byte[], size_t)
{
  return unsupported(c, "fmi3SerializeFMUState");
}
fmi3Status fmi3DeserializeFMUState(fmi3Instance c, const fmi3Byte[], size_t, fmi3FMUState *)
{
  return unsupported(c, "fmi3DeserializeFMUState");
}
fmi3Status fmi3GetDirectionalDerivative(
  fmi3Instance c, const fmi3ValueReference[], size_t, const fmi3ValueReference[], size_t, const fmi3Float64[], size_t,
  fmi3Float64[], size_t)
{
  return unsupported(c, "fmi3GetDirectionalDerivative");
}
fmi3Status fmi3GetAdjointDerivative(
  fmi3Instance c, const fmi3ValueReference[], size_t, const fmi3ValueReference[], size_t, const fmi3Float64[], size_t,
  fmi3Float64[], size_t)
{
  return unsupported(c, "fmi3GetAdjointDerivative");
}
fmi3Status fmi3EnterConfigurationMode(fmi3Instance c) { return unsupported(c, "fmi3EnterConfigurationMode"); }
fmi3Status fmi3ExitConfigurationMode(fmi3Instance c) { return unsupported(c, "fmi3ExitConfigurationMode"); }
fmi3Status fmi3GetIntervalDecimal(fmi3Instance c, const fmi3ValueReference[], size_t, fmi3Float64[], fmi3IntervalQualifier[])
{
  return unsupported(c, "fmi3GetIntervalDecimal");
}
fmi3Status fmi3GetIntervalFraction(
  fmi3Instance c, const fmi3ValueReference[], size_t, fmi3UInt64[], fmi3UInt64[], fmi3IntervalQualifier[])
{
  return unsupported(c, "fmi3GetIntervalFraction");
}
fmi3Status fmi3GetShiftDecimal(fmi3Instance c, const fmi3ValueReference[], size_t, fmi3Float64[])
{
  return unsupported(c, "fmi3GetShiftDecimal");
}
fmi3Status fmi3GetShiftFraction(fmi3Instance c, const fmi3ValueReference[], size_t, fmi3UInt64[], fmi3UInt64[])
{
  return unsupported(c, "fmi3GetShiftFraction");
}
fmi3Status fmi3SetIntervalDecimal(fmi3Instance c, const fmi3ValueReference[], size_t, const fmi3Float64[])
{
  return unsupported(c, "fmi3SetIntervalDecimal");
}
fmi3Status fmi3SetIntervalFraction(fmi3Instance c, const fmi3ValueReference[], size_t, const fmi3UInt64[], const fmi3UInt64[])
{
  return unsupported(c, "fmi3SetIntervalFraction");
}
fmi3Status fmi3SetShiftDecimal(fmi3Instance c, const fmi3ValueReference[], size_t, const fmi3Float64[])
{
  return unsupported(c, "fmi3SetShiftDecimal");
}
fmi3Status fmi3SetShiftFraction(fmi3Instance c, const fmi3ValueReference[], size_t, const fmi3UInt64[], const fmi3UInt64[])
{
  return unsupported(c, "fmi3SetShiftFraction");
}
fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance c) { return unsupported(c, "fmi3EvaluateDiscreteStates"); }
fmi3Status fmi3UpdateDiscreteStates(
  fmi3Instance c, fmi3Boolean *, fmi3Boolean *, fmi3Boolean *, fmi3Boolean *, fmi3Boolean *, fmi3Float64 *)
{
  return unsupported(c, "fmi3UpdateDiscreteStates");
}
fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance c) { return unsupported(c, "fmi3EnterContinuousTimeMode"); }
fmi3Status fmi3CompletedIntegratorStep(fmi3Instance c, fmi3Boolean, fmi3Boolean *, fmi3Boolean *)
{
  return unsupported(c, "fmi3CompletedIntegratorStep");
}
fmi3Status fmi3SetTime(fmi3Instance c, fmi3Float64) { return unsupported(c, "fmi3SetTime"); }
fmi3Status fmi3SetContinuousStates(fmi3Instance c, const fmi3Float64[], size_t)
{
  return unsupported(c, "fmi3SetContinuousStates");
}
fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance c, fmi3Float64[], size_t)
{
  return unsupported(c, "fmi3GetContinuousStateDerivatives");
}
fmi3Status fmi3GetEventIndicators(fmi3Instance c, fmi3Float64[], size_t) { return unsupported(c, "fmi3GetEventIndicators"); }
fmi3Status fmi3GetContinuousStates(fmi3Instance c, fmi3Float64[], size_t) { return unsupported(c, "fmi3GetContinuousStates"); }
fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance c, fmi3Float64[], size_t)
{
  return unsupported(c, "fmi3GetNominalsOfContinuousStates");
}
fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance c, size_t *)
{
  return unsupported(c, "fmi3GetNumberOfEventIndicators");
}
fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance c, size_t *)
{
  return unsupported(c, "fmi3GetNumberOfContinuousStates");
}
fmi3Status fmi3GetOutputDerivatives(fmi3Instance c, const fmi3ValueReference[], size_t, const fmi3Int32[], fmi3Float64[], size_t)
{
  return unsupported(c, "fmi3GetOutputDerivatives");
}
fmi3Status fmi3ActivateModelPartition(fmi3Instance c, fmi3ValueReference, fmi3Float64)
{
  return unsupported(c, "fmi3ActivateModelPartition");
}
} // extern "C"
