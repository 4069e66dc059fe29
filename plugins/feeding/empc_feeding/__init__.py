"""empc-feeding: robot-assisted bite acquisition for empc."""
