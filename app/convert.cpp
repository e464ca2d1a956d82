#include "app/commands.h"
namespace mocap::app {
void RegisterConvert(CLI::App&, int*) {}
}
