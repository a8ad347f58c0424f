// The variables' table of a native FMU (slave.hpp reads it; fmus/native_build.py generates its
// definition, variables.cpp, from the Python component's declarations).
#pragma once

#include <cstddef>

namespace cosim::fmu
{
  enum Causality { PARAMETER = 0, INPUT = 1, OUTPUT = 2 };
  enum Type { REAL = 0, INTEGER = 1, BOOLEAN = 2, STRING = 3 };

  /// One scalar variable: its name (vectors as name[1]..name[n]), causality, type, its slot in the
  /// store of its kind (the parameters of its type, the inputs, the outputs) and its start value.
  struct Var
  {
    const char * name;
    int causality;
    int type;
    int slot;
    const char * start;
  };

  extern const Var VARIABLES[];
  extern const std::size_t N_VARIABLES;
  extern const char * const MODEL_IDENTIFIER;
  extern const char * const INSTANTIATION_TOKEN;
} // namespace cosim::fmu
