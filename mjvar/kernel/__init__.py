"""The compiled evaluation kernel: its C source (`kernel.c`), the one compile recipe
(`build`) and its ctypes loader with the struct-layout checks (`native`)."""
