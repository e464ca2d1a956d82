#include "app/commands.h"
namespace mocap::app {
void RegisterInfo(CLI::App&, int*) {}
}
