// Temporary: the acquisition benchmark lands with the acquisition stage.
int main() { return 0; }
