"""The rig: driver interface, SimDriver, UdpDriver, wire protocol, safety layer, emulator, loop.

Import from the submodules (``hea_opt.rig.loop``, ``hea_opt.rig.driver`` ...); this
package imports nothing heavy on its own.
"""
