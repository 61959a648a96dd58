// orthocal: the command-line tool. Subcommands live in <name>_command.cc.
#include <malloc.h>

#include "cli_support.h"

int main(int argc, char** argv) {
  // The fits allocate and free matrices of a few MB many times over; glibc would hand each back
  // to the kernel and fault its pages in again (a fifth of a camera calibration's time). Keep
  // them in the heap instead.
  mallopt(M_MMAP_THRESHOLD, 256 << 20);
  mallopt(M_TRIM_THRESHOLD, 512 << 20);
  return orthocal::cli::RunMain(argc, argv);
}
