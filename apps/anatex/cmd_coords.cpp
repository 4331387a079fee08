#include "common.h"
namespace anatex::cli {
void registerCoords(CLI::App& app) { (void)app; }
}
