# headchair_panel: the caregiver's web page. --host / --port on the command line win over these.
# Anything but a loopback host serves the chair's own network: every control then needs the
# token printed at start (docs/people.md, token model).
/**/headchair_panel:
  ros__parameters:
    host: 127.0.0.1              # bind address; 0.0.0.0 or the chair's LAN address for a tablet
    port: 8080                   # TCP port (0: any free port, printed at start)
    token: ''                    # control token; empty: a new random one at every start
    require_token_in_url: false  # true: even the local page needs #token= (a shared kiosk)
    image_rate: 10.0             # Hz, largest debug-image JPEG rate; range [0.5, 30]
    jpeg_quality: 70             # JPEG quality; range [10, 95]
