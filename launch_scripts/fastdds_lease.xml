<?xml version="1.0" encoding="UTF-8" ?>
<!-- The bring-up's DDS participant lease: 4 s instead of FastDDS's 20 s, announced every 0.5 s
     (as fastdds_discovery.xml, so late joiners are found quickly),
     so the rest of the graph notices a crashed node (e.g. motion_server, which restart-on-death
     then replaces) within ~4 s. Loaded through FASTRTPS_DEFAULT_PROFILES_FILE by
     hrc_bringup.py unless that variable is already set; rmw_fastrtps honours these discovery
     settings with localhost discovery (transports it overrides). -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <participant profile_name="hrc_bringup_lease" is_default_profile="true">
    <rtps>
      <builtin>
        <discovery_config>
          <leaseDuration><sec>4</sec></leaseDuration>
          <leaseAnnouncement><nanosec>500000000</nanosec></leaseAnnouncement>
        </discovery_config>
      </builtin>
    </rtps>
  </participant>
</profiles>
