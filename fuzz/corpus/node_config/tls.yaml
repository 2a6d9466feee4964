key_format: rmw_zenoh
zenoh: {listen: [tls/127.0.0.1:7448], plain_tcp: off, tls: {root_ca: ca.pem, certificate: n.crt, private_key: n.key}, allowed_peers: [base]}
