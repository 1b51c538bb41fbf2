color: { width: 4294967936, height: 0x1e0 }
