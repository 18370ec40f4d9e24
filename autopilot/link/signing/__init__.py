"""MAVLink 2 message signing on raw frames: the vehicle's and the sim's side.

Implements mavlink.io "Message Signing" (guide/message_signing.md) with no sockets and no
clock of its own (the caller passes the wall clock in). One module per concept:

- :mod:`.clock`: the signing timestamp (10 us units since 2015-01-01 GMT) and
  :class:`~.clock.SigningClock`, a process's sender and receiver timestamp;
- :mod:`.signer`: :class:`~.signer.Signer`, which signs outgoing frames, and
  :func:`~.signer.strip_signature`, its inverse;
- :mod:`.verifier`: :class:`~.verifier.Verifier`, which accepts incoming frames with
  replay protection and reports the rejected ones;
- :mod:`.keys`: taking a key, from a key file (``--signing-key FILE``) or a SETUP_SIGNING
  message. Making keys, writing key files and passphrases are the ground tools' work
  (``gcs_tools.signing.keys``), which ``autopilot`` never imports.

The frame layout itself (start bytes, lengths, the signed flag) is
:mod:`autopilot.link.frame`.

A signed MAVLink 2 frame has the 0x01 bit of its incompat flags set and 13 bytes appended
after the CRC: link id (1 byte), timestamp (6 bytes, little endian) and signature (6
bytes), where::

    signature = first 6 bytes of SHA-256(secret_key + header + payload + CRC + link_id
                                         + timestamp)
"""
