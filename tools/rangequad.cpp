// Temporary entry point while the command line is being written (replaced in the next commits).
#include <cstdio>
int main() { std::puts("rangequad 0.1.0"); return 0; }
