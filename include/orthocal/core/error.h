#pragma once
// Errors that orthocal reports to its users.

#include <stdexcept>
#include <string>

namespace orthocal {

// Input the user can fix: a file, field, flag, degree or point set that cannot be used as given.
// The message is one line that names what is wrong and where, and says how to fix it.
// The command-line tool reports it on stderr and exits with code 2.
class InputError : public std::runtime_error {
 public:
  explicit InputError(const std::string& message) : std::runtime_error(message) {}
};

}  // namespace orthocal
