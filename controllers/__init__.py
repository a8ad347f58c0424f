"""Control laws for UAV platoons, pure numpy: no FMI, no logging, no I/O.

Implements Wang, Fang, Li, "Predefined-Time Platoon Control of Unmanned Aerial Vehicle with
Range-Limited Communication" (Drones 2024, 8, 263) as reconstructed in control-law.md.
"""
