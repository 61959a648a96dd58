#pragma once
// Errors that orthocal reports to its users, and the numerical failures its estimators report to
// their callers.

#include <stdexcept>
#include <string>

namespace orthocal {

// What orthocal reports, of either kind below. Catch it where any failure of a step is recorded
// rather than fatal (compare's table marks a method that fails on a fold).
class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& message) : std::runtime_error(message) {}
};

// Input the user can fix: a file, field, flag, degree or point set that cannot be used as given.
// The message is one line that names what is wrong and where, and says how to fix it.
// The command-line tool reports it on stderr and exits with code 2.
class InputError : public Error {
 public:
  explicit InputError(const std::string& message) : Error(message) {}
};

// An estimate that the numbers cannot give: a point set too small or too close to singular for an
// exponent set, a point outside a projection's domain, a factorisation or solver that fails. A
// stage that tries several candidates (degrees, models, starts) catches it and tries the next;
// where none is left, the stage says in an InputError what the user can change. One that escapes
// to the command-line tool is a runtime failure, exit code 1.
class NumericalFailure : public Error {
 public:
  explicit NumericalFailure(const std::string& message) : Error(message) {}
};

}  // namespace orthocal
