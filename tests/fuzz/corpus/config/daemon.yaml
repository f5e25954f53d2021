daemon:
  rate_hz: 500
  auto_enable: true
  command_key: /x
  lcm_url: "udpm://239.255.76.67:7667?ttl=0"
