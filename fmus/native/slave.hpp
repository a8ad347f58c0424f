// The FMI 2.0 co-simulation interface of a native FMU: a component of the compiled core
// (cosim/compiled_core) behind the C API, with no interpreter behind it. Included once by each
// native FMU's source, after the variables' table that `cosim build-fmus` writes from the Python
// component's own declarations (fmus/native_build.py: VARIABLES, in value-reference order, and
// MODEL_IDENTIFIER, INSTANTIATION_TOKEN): so every name, start, unit and causality is declared once,
// in Python, and this file knows them only by that table.
//
// The lifecycle is the one the Python slaves had (fmus/slave.py): setting a parameter rebuilds the
// component at the next use, setting an input in initialization mode re-initializes it at the next
// output read, an error in building or stepping is fmi2Error with the message through the master's
// logger and the component's name, never a crash.
#pragma once

#include "fmi2Functions.h"
#include "variables.hpp"

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

namespace cosim::fmu
{
  /// What a component reads when it is built: the parameters by name, where the FMU's resources are.
  class Parameters;

  /// A native component: built from the parameters over the FMU's flat input and output arrays.
  class Component
  {
  public:
    virtual ~Component() = default;
    /// The outputs at t0 from the inputs set so far (initialization mode and after it).
    virtual void initialize(double t0) = 0;
    /// One communication step [t, t + h] under the inputs held.
    virtual void step(double t, double h) = 0;
  };
} // namespace cosim::fmu

// the generated table (fmus/native_build.py) and the FMU's own component factory
namespace cosim::fmu
{
  std::unique_ptr<Component> make_component(const Parameters & p, double * u, double * y, double t0);

  struct Instance
  {
    std::string name, resources;
    fmi2CallbackFunctions cb{};
    // an FMI 3.0 instance's logger (slave3.hpp): its environment and fmi3LogMessageCallback
    void * env3 = nullptr;
    void (*log3)(void *, int, const char *, const char *) = nullptr;
    std::vector<double> reals; // the Real parameters by slot
    std::vector<int> ints;     // the Integer and Boolean parameters by slot
    std::vector<std::string> strings;
    std::vector<double> u, y; // the inputs and outputs, flat
    std::unique_ptr<Component> component;
    bool params_dirty = true, inputs_dirty = true, in_init = false;
    double t0 = 0.0, time = 0.0;
    std::string error;

    void log(fmi2Status s, const std::string & msg) const
    {
      // the message is the format itself, with any '%' replaced (FMPy's Python logger prints it as is)
      std::string safe = msg;
      for (char & c : safe)
        if (c == '%')
          c = '?';
      const char * category = s == fmi2OK ? "logAll" : "logStatusError";
      if (log3) // fmi3Status has fmi2Status's values for OK, warning, discard, error, fatal
        log3(env3, (int)s, category, safe.c_str()); // the messages name the instance themselves
      else if (cb.logger)
        cb.logger(cb.componentEnvironment, name.c_str(), s, category, safe.c_str());
    }
  };

  class Parameters
  {
  public:
    explicit Parameters(const Instance & i) : i_(i) {}

    double real(const char * name) const { return i_.reals[slot(name, REAL)]; }
    std::vector<double> reals(const char * name, int n) const
    {
      std::vector<double> out;
      for (int k = 1; k <= n; ++k)
        out.push_back(i_.reals[slot((std::string(name) + "[" + std::to_string(k) + "]").c_str(), REAL)]);
      return out;
    }
    int integer(const char * name) const { return i_.ints[slot(name, INTEGER)]; }
    bool boolean(const char * name) const { return i_.ints[slot(name, BOOLEAN)] != 0; }
    const std::string & string(const char * name) const { return i_.strings[slot(name, STRING)]; }
    const std::string & resources() const { return i_.resources; }

    /// Where a variable's entries start in the flat inputs (or outputs): name as declared, "tau".
    static int start(const char * name, int causality)
    {
      const std::string one(name), first = one + "[1]";
      for (std::size_t k = 0; k < N_VARIABLES; ++k)
        if (VARIABLES[k].causality == causality && (one == VARIABLES[k].name || first == VARIABLES[k].name))
          return VARIABLES[k].slot;
      throw std::logic_error(std::string("the FMU declares no ") + (causality == INPUT ? "input " : "output ") + name);
    }

  private:
    static int slot(const char * name, int type)
    {
      for (std::size_t k = 0; k < N_VARIABLES; ++k)
        if (VARIABLES[k].causality == PARAMETER && VARIABLES[k].type == type && std::strcmp(VARIABLES[k].name, name) == 0)
          return VARIABLES[k].slot;
      throw std::logic_error(std::string("the FMU declares no parameter ") + name);
    }
    const Instance & i_;
  };

  /// A resource file's path: the FMU's resources folder (a file:// URI or a path) and a relative name.
  inline std::string resource_path(const std::string & resources, const std::string & relative)
  {
    std::string root = resources;
    if (root.rfind("file:///", 0) == 0)
      root = root.substr(7);
    else if (root.rfind("file:/", 0) == 0)
      root = root.substr(5);
    std::string decoded; // %20 and the like
    for (std::size_t k = 0; k < root.size(); ++k)
      if (root[k] == '%' && k + 2 < root.size())
      {
        decoded += (char)std::strtol(root.substr(k + 1, 2).c_str(), nullptr, 16);
        k += 2;
      }
      else
        decoded += root[k];
    if (!decoded.empty() && decoded.back() != '/')
      decoded += '/';
    return decoded + relative;
  }

  inline Instance * of(fmi2Component c) { return static_cast<Instance *>(c); }

  /// (Re)build after parameter changes, re-initialize after input changes; the error kept for the
  /// next call that reports (exitInitializationMode, doStep).
  inline void refresh(Instance & i)
  {
    try
    {
      if (i.params_dirty || !i.component)
      {
        i.component.reset();
        i.component = make_component(Parameters(i), i.u.data(), i.y.data(), i.t0);
        i.params_dirty = false, i.inputs_dirty = true;
      }
      if (i.inputs_dirty)
      {
        i.component->initialize(i.t0);
        i.inputs_dirty = false;
      }
      i.error.clear();
    }
    catch (const std::exception & e)
    {
      i.error = e.what();
      i.params_dirty = true;
    }
  }

  inline bool valid_vr(unsigned int vr) { return vr < N_VARIABLES; }

  /// Every variable at its start (a new instance, and reset).
  inline void set_starts(Instance & i)
  {
    for (std::size_t k = 0; k < N_VARIABLES; ++k)
    {
      const Var & v = VARIABLES[k];
      auto grow = [&](auto & store) {
        if (store.size() <= (std::size_t)v.slot)
          store.resize(v.slot + 1);
      };
      if (v.causality == PARAMETER && v.type == REAL)
        grow(i.reals), i.reals[v.slot] = std::strtod(v.start, nullptr);
      else if (v.causality == PARAMETER && v.type == STRING)
        grow(i.strings), i.strings[v.slot] = v.start;
      else if (v.causality == PARAMETER)
        grow(i.ints), i.ints[v.slot] = std::strcmp(v.start, "true") == 0 ? 1 : std::atoi(v.start);
      else if (v.causality == INPUT)
        grow(i.u), i.u[v.slot] = std::strtod(v.start, nullptr);
      else
        grow(i.y), i.y[v.slot] = std::strtod(v.start, nullptr);
    }
  }

  /// Back to the state after instantiation: every variable at its start, the component to be built.
  inline void reset(Instance & i)
  {
    i.component.reset();
    i.params_dirty = i.inputs_dirty = true, i.in_init = false, i.error.clear();
    set_starts(i);
  }

  /// exitInitializationMode: the component built and initialized, or the error logged.
  inline bool exit_initialization(Instance & i)
  {
    refresh(i);
    i.in_init = false;
    if (!i.error.empty())
    {
      i.log(fmi2Error, i.name + ": initialization failed: " + i.error);
      return false;
    }
    return true;
  }

  /// doStep: one step of the component, or the error logged.
  inline bool do_step(Instance & i, double t, double h)
  {
    if (!i.error.empty() || !i.component)
    {
      i.log(fmi2Error, i.name + ": not initialized: " + (i.error.empty() ? "exitInitializationMode first" : i.error));
      return false;
    }
    try
    {
      i.component->step(t, h);
      i.time = t + h;
      return true;
    }
    catch (const std::exception & e)
    {
      i.error = e.what();
      char at[64];
      std::snprintf(at, sizeof at, "%.6f", t);
      i.log(fmi2Error, i.name + ": doStep at t = " + at + " s failed: " + i.error);
      return false;
    }
  }
} // namespace cosim::fmu

extern "C" {

using namespace cosim::fmu;

const char * fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char * fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(
  fmi2String name, fmi2Type type, fmi2String token, fmi2String resources, const fmi2CallbackFunctions * cb,
  fmi2Boolean visible, fmi2Boolean logging)
{
  (void)visible, (void)logging;
  auto i = std::make_unique<Instance>();
  i->name = name ? name : "";
  if (cb)
    i->cb = *cb;
  if (type != fmi2CoSimulation)
  {
    i->log(fmi2Error, i->name + ": " + MODEL_IDENTIFIER + " is a co-simulation FMU only");
    return nullptr;
  }
  if (!token || std::strcmp(token, INSTANTIATION_TOKEN) != 0)
  {
    i->log(fmi2Error, i->name + ": the GUID does not match this binary's (" + INSTANTIATION_TOKEN + ")");
    return nullptr;
  }
  i->resources = resources ? resources : "";
  set_starts(*i);
  return i.release();
}

void fmi2FreeInstance(fmi2Component c) { delete of(c); }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cats[])
{
  (void)c, (void)on, (void)n, (void)cats;
  return fmi2OK;
}

fmi2Status fmi2SetupExperiment(
  fmi2Component c, fmi2Boolean tolDef, fmi2Real tol, fmi2Real start, fmi2Boolean stopDef, fmi2Real stop)
{
  (void)tolDef, (void)tol, (void)stopDef, (void)stop;
  of(c)->t0 = of(c)->time = start;
  of(c)->params_dirty = true;
  return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
  of(c)->in_init = true;
  return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) { return exit_initialization(*of(c)) ? fmi2OK : fmi2Error; }

fmi2Status fmi2Terminate(fmi2Component c)
{
  (void)c;
  return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c)
{
  reset(*of(c));
  return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real value[])
{
  Instance & i = *of(c);
  if (i.in_init)
    refresh(i);
  for (size_t k = 0; k < n; ++k)
  {
    if (!valid_vr(vr[k]) || VARIABLES[vr[k]].type != REAL)
      return i.log(fmi2Error, i.name + ": fmi2GetReal of value reference " + std::to_string(vr[k]) + ", not a Real"), fmi2Error;
    const Var & v = VARIABLES[vr[k]];
    value[k] = v.causality == PARAMETER ? i.reals[v.slot] : v.causality == INPUT ? i.u[v.slot] : i.y[v.slot];
  }
  return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real value[])
{
  Instance & i = *of(c);
  for (size_t k = 0; k < n; ++k)
  {
    if (!valid_vr(vr[k]) || VARIABLES[vr[k]].type != REAL || VARIABLES[vr[k]].causality == OUTPUT)
      return i.log(fmi2Error, i.name + ": fmi2SetReal of value reference " + std::to_string(vr[k]) + ", not a Real parameter or input"), fmi2Error;
    const Var & v = VARIABLES[vr[k]];
    if (v.causality == PARAMETER)
      i.reals[v.slot] = value[k], i.params_dirty = true;
    else
      i.u[v.slot] = value[k], i.inputs_dirty = true;
  }
  return fmi2OK;
}

static fmi2Status get_ints(fmi2Component c, const fmi2ValueReference vr[], size_t n, int value[], int type, const char * what)
{
  Instance & i = *of(c);
  for (size_t k = 0; k < n; ++k)
  {
    if (!valid_vr(vr[k]) || VARIABLES[vr[k]].type != type)
      return i.log(fmi2Error, i.name + ": " + what + " of value reference " + std::to_string(vr[k])), fmi2Error;
    value[k] = i.ints[VARIABLES[vr[k]].slot];
  }
  return fmi2OK;
}

static fmi2Status set_ints(fmi2Component c, const fmi2ValueReference vr[], size_t n, const int value[], int type, const char * what)
{
  Instance & i = *of(c);
  for (size_t k = 0; k < n; ++k)
  {
    if (!valid_vr(vr[k]) || VARIABLES[vr[k]].type != type)
      return i.log(fmi2Error, i.name + ": " + what + " of value reference " + std::to_string(vr[k])), fmi2Error;
    i.ints[VARIABLES[vr[k]].slot] = type == BOOLEAN ? (value[k] != 0) : value[k];
    i.params_dirty = true;
  }
  return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer value[])
{
  return get_ints(c, vr, n, value, INTEGER, "fmi2GetInteger");
}
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer value[])
{
  return set_ints(c, vr, n, value, INTEGER, "fmi2SetInteger");
}
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean value[])
{
  return get_ints(c, vr, n, value, BOOLEAN, "fmi2GetBoolean");
}
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean value[])
{
  return set_ints(c, vr, n, value, BOOLEAN, "fmi2SetBoolean");
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String value[])
{
  Instance & i = *of(c);
  for (size_t k = 0; k < n; ++k)
  {
    if (!valid_vr(vr[k]) || VARIABLES[vr[k]].type != STRING)
      return i.log(fmi2Error, i.name + ": fmi2GetString of value reference " + std::to_string(vr[k])), fmi2Error;
    value[k] = i.strings[VARIABLES[vr[k]].slot].c_str();
  }
  return fmi2OK;
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String value[])
{
  Instance & i = *of(c);
  for (size_t k = 0; k < n; ++k)
  {
    if (!valid_vr(vr[k]) || VARIABLES[vr[k]].type != STRING || !value[k])
      return i.log(fmi2Error, i.name + ": fmi2SetString of value reference " + std::to_string(vr[k])), fmi2Error;
    i.strings[VARIABLES[vr[k]].slot] = value[k];
    i.params_dirty = true;
  }
  return fmi2OK;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
  (void)noSetFMUStatePriorToCurrentPoint;
  return do_step(*of(c), t, h) ? fmi2OK : fmi2Error;
}

fmi2Status fmi2CancelStep(fmi2Component c)
{
  (void)c;
  return fmi2Error;
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status * value)
{
  (void)c, (void)s, (void)value;
  return fmi2Discard;
}
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real * value)
{
  if (s != fmi2LastSuccessfulTime)
    return fmi2Discard;
  *value = of(c)->time;
  return fmi2OK;
}
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer * value)
{
  (void)c, (void)s, (void)value;
  return fmi2Discard;
}
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean * value)
{
  (void)c, (void)s, (void)value;
  return fmi2Discard;
}
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String * value)
{
  (void)c, (void)s, (void)value;
  return fmi2Discard;
}

// not supported (canGetAndSetFMUstate, canSerializeFMUstate, providesDirectionalDerivative are false)
fmi2Status fmi2GetFMUstate(fmi2Component, fmi2FMUstate *) { return fmi2Error; }
fmi2Status fmi2SetFMUstate(fmi2Component, fmi2FMUstate) { return fmi2Error; }
fmi2Status fmi2FreeFMUstate(fmi2Component, fmi2FMUstate *) { return fmi2Error; }
fmi2Status fmi2SerializedFMUstateSize(fmi2Component, fmi2FMUstate, size_t *) { return fmi2Error; }
fmi2Status fmi2SerializeFMUstate(fmi2Component, fmi2FMUstate, fmi2Byte[], size_t) { return fmi2Error; }
fmi2Status fmi2DeSerializeFMUstate(fmi2Component, const fmi2Byte[], size_t, fmi2FMUstate *) { return fmi2Error; }
fmi2Status fmi2GetDirectionalDerivative(
  fmi2Component, const fmi2ValueReference[], size_t, const fmi2ValueReference[], size_t, const fmi2Real[], fmi2Real[])
{
  return fmi2Error;
}
fmi2Status fmi2SetRealInputDerivatives(fmi2Component, const fmi2ValueReference[], size_t, const fmi2Integer[], const fmi2Real[])
{
  return fmi2Error;
}
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component, const fmi2ValueReference[], size_t, const fmi2Integer[], fmi2Real[])
{
  return fmi2Error;
}
} // extern "C"

#include "slave3.hpp" // the FMI 3.0 interface of the same instance
