#include "common.h"
namespace anatex::cli {
void registerPhantom(CLI::App& app) { (void)app; }
}
