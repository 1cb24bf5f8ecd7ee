// hapnet-slave: the slave side of the bilateral system.
#include "hapnet/node/node_main.hpp"

int main(int argc, char** argv) {
  return hapnet::node::NodeMain(hapnet::control::Side::kSlave, argc, argv);
}
