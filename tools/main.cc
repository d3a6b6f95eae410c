// The footscan command: dispatches to the subcommands registered by tools/cmd_*.cc.
#include <iostream>

#include "tools/command_registry.h"

int main(int argc, char** argv) { return footscan::RunFootscan(argc, argv, std::cout, std::cerr); }
