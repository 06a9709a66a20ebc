"""The click commands, one module each: parse flags, call one library function, render."""
