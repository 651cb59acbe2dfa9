# i oflg-.invo: ®ßqstyle keysalgoh§Yickalitrueqstyle t_stepp: 2<000
? bot: hopper
vae_l