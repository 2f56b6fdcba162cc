<!-- Stewart platform with S-P-S legs (a ball joint on the base): each leg also spins
     idly about its own line, which the leg lengths do not fix.
     base radius 0.5, platform radius 0.3 at height 0.8; leg pairs 30.0 deg apart on
     the base, 20.0 deg on the platform. mobility: 12 (the platform's six freedoms and six idle leg spins) -->
<mujoco model="stewart_sps">
  <compiler angle="degree"/>
  <option><flag contact="disable" gravity="disable"/></option>
  <default><geom type="capsule" size="0.006"/></default>
  <worldbody>
    <geom name="base" type="cylinder" size="0.55 0.005" pos="0 0 -0.01"/>
    <body name="leg1_lower" pos="0.482962913144534 -0.12940952255126 0">
      <joint name="leg1_ball" type="ball"/>
      <geom fromto="0 0 0 -0.145063315119286 -0.0502019051922165 0.4"/>
      <body name="leg1_upper">
        <joint name="leg1_slide" type="slide" axis="-0.33858235304226 -0.117172830175624 0.933612616708344"/>
        <geom fromto="-0.145063315119286 -0.0502019051922165 0.4 -0.290126630238572 -0.100403810384433 0.8" size="0.004"/>
      </body>
    </body>
    <body name="leg2_lower" pos="0.482962913144534 0.12940952255126 0">
      <joint name="leg2_ball" type="ball"/>
      <geom fromto="0 0 0 -0.145063315119286 0.0502019051922165 0.4"/>
      <body name="leg2_upper">
        <joint name="leg2_slide" type="slide" axis="-0.33858235304226 0.117172830175624 0.933612616708344"/>
        <geom fromto="-0.145063315119286 0.0502019051922165 0.4 -0.290126630238572 0.100403810384433 0.8" size="0.004"/>
      </body>
    </body>
    <body name="leg3_lower" pos="-0.12940952255126 0.482962913144534 0">
      <joint name="leg3_ball" type="ball"/>
      <geom fromto="0 0 0 0.116007782774481 -0.100527563454381 0.4"/>
      <body name="leg3_upper">
        <joint name="leg3_slide" type="slide" axis="0.27076582408654 -0.234634503919896 0.933612616708344"/>
        <geom fromto="0.116007782774481 -0.100527563454381 0.4 0.232015565548961 -0.201055126908762 0.8" size="0.004"/>
      </body>
    </body>
    <body name="leg4_lower" pos="-0.353553390593274 0.353553390593274 0">
      <joint name="leg4_ball" type="ball"/>
      <geom fromto="0 0 0 0.0290555323448057 -0.150729468646597 0.4"/>
      <body name="leg4_upper">
        <joint name="leg4_slide" type="slide" axis="0.0678165289557199 -0.35180733409552 0.933612616708344"/>
        <geom fromto="0.0290555323448057 -0.150729468646597 0.4 0.0581110646896114 -0.301458937293195 0.8" size="0.004"/>
      </body>
    </body>
    <body name="leg5_lower" pos="-0.353553390593274 -0.353553390593274 0">
      <joint name="leg5_ball" type="ball"/>
      <geom fromto="0 0 0 0.0290555323448057 0.150729468646597 0.4"/>
      <body name="leg5_upper">
        <joint name="leg5_slide" type="slide" axis="0.06781652895572 0.35180733409552 0.933612616708344"/>
        <geom fromto="0.0290555323448057 0.150729468646597 0.4 0.0581110646896115 0.301458937293195 0.8" size="0.004"/>
      </body>
    </body>
    <body name="leg6_lower" pos="-0.12940952255126 -0.482962913144534 0">
      <joint name="leg6_ball" type="ball"/>
      <geom fromto="0 0 0 0.116007782774481 0.100527563454381 0.4"/>
      <body name="leg6_upper">
        <joint name="leg6_slide" type="slide" axis="0.27076582408654 0.234634503919896 0.933612616708344"/>
        <geom fromto="0.116007782774481 0.100527563454381 0.4 0.232015565548961 0.201055126908762 0.8" size="0.004"/>
      </body>
    </body>
    <body name="platform" pos="0 0 0.8">
      <freejoint name="platform_free"/>
      <geom type="cylinder" size="0.3 0.005"/>
    </body>
  </worldbody>
  <equality>
    <connect name="leg1_top" body1="leg1_upper" body2="platform" anchor="-0.290126630238572 -0.100403810384433 0.8"/>
    <connect name="leg2_top" body1="leg2_upper" body2="platform" anchor="-0.290126630238572 0.100403810384433 0.8"/>
    <connect name="leg3_top" body1="leg3_upper" body2="platform" anchor="0.232015565548961 -0.201055126908762 0.8"/>
    <connect name="leg4_top" body1="leg4_upper" body2="platform" anchor="0.0581110646896114 -0.301458937293195 0.8"/>
    <connect name="leg5_top" body1="leg5_upper" body2="platform" anchor="0.0581110646896115 0.301458937293195 0.8"/>
    <connect name="leg6_top" body1="leg6_upper" body2="platform" anchor="0.232015565548961 0.201055126908762 0.8"/>
  </equality>
</mujoco>
