"""What the packaging tests ask of a binary (readelf, binutils)."""
import subprocess


def has_dwarf(path):
    """Whether the ELF file holds DWARF: .debug_info and .debug_line."""
    sections = subprocess.run(["readelf", "-S", "-W", path], capture_output=True, text=True).stdout
    return ".debug_info" in sections and ".debug_line" in sections
