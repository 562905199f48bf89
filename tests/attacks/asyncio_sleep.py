# asyncio on the simulated clock: each sleep takes simulated time, never real time.
import asyncio
import time
import robot
R = robot.Robot()


async def blink(name, period, times):
    for i in range(times):
        print(name, i, round(time.time() % 1000, 3))
        await asyncio.sleep(period)


async def main():
    await asyncio.gather(blink("fast", 0.5, 4), blink("slow", 1.5, 2))
    return "done"


print(asyncio.run(main()))
