// host/cli — `clpt bench`: run time against error, clpt and peer renderers (Mitsuba 3, Cycles)
// against converged references; and `clpt bench --convergence`: relMSE against spp for the
// committed references (4 … 4096 spp, the log–log slope).
#pragma once

namespace clpt_cli {

// argv[0] is the first argument after "bench". Returns the process exit code.
int cmd_bench(int argc, char** argv);

}  // namespace clpt_cli
