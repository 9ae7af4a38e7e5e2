#pragma once
// The error hierarchy. Library code throws these; the CLI catches them once and maps them to exit codes:
// InputError and IoError -> 2 (the user can fix the input), everything else -> 1 (internal failure).
// Messages name the file and, where there is one, the field or line: "scene.json: line 4, column 7: ...".
#include <stdexcept>
#include <string>

namespace rangequad {

class Error : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

// The input is wrong: malformed file, unknown primitive, a value out of range, a missing field.
class InputError : public Error {
public:
    using Error::Error;
};

// The quads asked for are finer than the range images resolve (the parametrization refuses quads below a few
// pixel spacings). Still an input error (exit 2) where the parametrization is asked for by name; the voxel
// quads of `mesh --method auto` do not depend on the pixels and take over instead.
class ResolutionError : public InputError {
public:
    using InputError::InputError;
};

// A file cannot be opened, read or written (missing, truncated, no permission).
class IoError : public Error {
public:
    using Error::Error;
};

// A result violates a topological guarantee (non-manifold, open where it must be closed).
class TopologyError : public Error {
public:
    using Error::Error;
};

// A numerical solver failed (factorization, no convergence).
class SolverError : public Error {
public:
    using Error::Error;
};

}  // namespace rangequad
